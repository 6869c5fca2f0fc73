"""What a wheel holds: every data file inside the packages is named by pyproject's package-data,
so an install that is not editable (a wheel, a git URL) finds the kitchen's scene and the goal
grammar."""

from pathlib import Path

import tomllib

ROOT = Path(__file__).parents[1]


def test_every_data_file_of_the_packages_is_package_data():
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    data = cfg["package-data"]
    packages = cfg["packages"]["find"]["include"]
    roots = sorted({p.rstrip("*") for p in packages})
    missing = []
    for top in roots:
        for f in (ROOT / top).rglob("*"):
            if f.is_dir() or f.suffix in (".py", ".pyc") or "__pycache__" in f.parts or f.name.startswith("."):
                continue
            rel = f.relative_to(ROOT / top)
            if not any(rel.match(g) and len(rel.parts) == len(Path(g).parts) for g in data.get(top, [])):
                missing.append(f.relative_to(ROOT).as_posix())
    assert not missing, f"data files a wheel would leave out (add them to package-data): {missing}"
    for top, globs in data.items():  # and every glob names something
        for g in globs:
            assert list((ROOT / top).glob(g)), f"package-data {top}: {g} matches nothing"

"""One module per command: ``add_parser(sub)`` (its argparse part, light to import) and
``run(args)``, which imports what the command needs and calls the library."""

#: the commands, in the order ``vis2plan --help`` lists them
COMMANDS = ("play", "import", "world-files", "track", "symbolize", "graph", "export", "solve", "compare", "train", "plan", "eval", "demo", "report")

#: a command whose module is not named as the command (``import`` is a Python keyword)
_MODULES = {"import": "import_data", "world-files": "world_files"}


def module_name(name: str) -> str:
    """The module of command ``name``."""
    return f"vis2plan.commands.{_MODULES.get(name, name)}"


def settings(name: str, **values):
    """The settings of command ``name`` as its ``run(args)`` takes them: the defaults of its
    options (from its own parser, so there is one place for them) with ``values`` over them.
    Library callers (the demo) call commands this way, with typed values, not argv strings."""
    import argparse
    import importlib

    if name not in COMMANDS:
        raise ValueError(f"unknown command {name!r}")
    sub = argparse.ArgumentParser().add_subparsers()
    importlib.import_module(module_name(name)).add_parser(sub)
    parser = sub.choices[name]
    defaults = {a.dest: a.default for a in parser._actions if a.dest != "help"}
    args = argparse.Namespace(command=name, **defaults, **parser._defaults)  # _defaults: set_defaults(func=run)
    unknown = sorted(set(values) - set(vars(args)))
    if unknown:
        raise TypeError(f"vis2plan {name} has no setting {unknown[0]!r}")
    for key, value in values.items():
        setattr(args, key, value)
    missing = [a.dest for a in parser._actions if a.required and getattr(args, a.dest) is None]
    if missing:
        raise TypeError(f"vis2plan {name} needs {', '.join(missing)}")
    return args


def run_command(name: str, **values) -> int:
    """Run command ``name`` with ``settings(name, **values)``; user errors are raised, not printed."""
    args = settings(name, **values)
    return int(args.func(args) or 0)

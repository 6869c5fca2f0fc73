"""Feature-extraction throughput of ``embedded`` (target >= 2000 frames/s on 2 cores).

Extracts the features of every episode of a play set (no cache) with 1 and with 2 worker
processes, HDF5 reading and decompression included, and prints frames/s, for each extractor of
``--features`` in the same run (by default the kitchen's ``embedded`` and LIBERO's
``embedded:support-only``); the SigLIP-style baseline is not run (no weights here).  Then the time the rest of the stage takes on the cached
features, with rest views and same-state links (which read the frames around every keyframe
again) and without them.

    python benchmarks/symbolize_speed.py [--episodes 12] [--seed 9101] [--play PATH]
                                         [--features embedded,embedded:support-only]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

OBJECTS = ["bowl", "pan", "stove"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=12)
    ap.add_argument("--seed", type=int, default=9101)
    ap.add_argument("--play", help="a play set to read instead of generating one")
    ap.add_argument("--features", default="embedded,embedded:support-only",
                    help="comma-separated feature extractors to time (default embedded,embedded:support-only)")
    args = ap.parse_args()
    specs = [f for f in args.features.split(",") if f]
    # imported here, not at the top: every worker process imports this script again on start
    from sim import PlayConfig, PlayData, generate_play
    from symbolize import SymbolizeConfig, symbolize
    from symbolize.extract import extract_all

    with tempfile.TemporaryDirectory() as tmp:
        path = args.play or os.path.join(tmp, "play.h5")
        if not args.play:
            generate_play(PlayConfig(episodes=args.episodes, seed=args.seed, workers=2), path)
        with PlayData(path) as play:
            frames = play.total
            for spec in specs:
                for workers in (1, 2):
                    t0 = time.perf_counter()
                    extract_all(play, OBJECTS, spec, None, workers)
                    dt = time.perf_counter() - t0
                    print(f"{spec + ' features,':32s} {workers} worker(s): {frames / dt:7.0f} frames/s "
                          f"({frames} frames, 3 objects, {dt:.1f} s incl. process start)"
                          + ("   target >= 2000 on 2 cores" if workers == 2 else ""), flush=True)
            # the rest of the stage on cached features: with and without rest views and links
            cache = os.path.join(tmp, "cache")
            extract_all(play, OBJECTS, "embedded", cache, 2)
            for name, extra in (("rest views + links (default)", {}),
                                ("keyframe views, no links (before)", {"rest_window": 0, "link_states": False})):
                t = symbolize(play, SymbolizeConfig(objects=OBJECTS, workers=2, **extra), cache_dir=cache).timings
                rest = t["rest_views_s"]
                print(f"after the features, {name:34s}: {t['total_s'] - t['features_s']:5.1f} s, of which rest "
                      f"views {rest:5.1f} s" + (f" ({frames / rest:.0f} frames/s of play)" if rest > 0.05 else ""))


if __name__ == "__main__":
    main()

"""``python -m flexarm tune TUNE.toml``: the Python package's commands (the Rust
binary ``flexarm`` has the others). docs/sweeps.md, "Tuning a law"."""

import sys


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if not args or args[0] in ("-h", "--help"):
        print("usage: python -m flexarm tune TUNE.toml [-o TUNED.toml] [--history FILE.json] [--force]")
        return 0 if args else 2
    if args[0] != "tune":
        print(f"error: unknown command {args[0]!r}; the Python package's command is `tune` (the others are the flexarm binary's)", file=sys.stderr)
        return 2
    from ._tune_file import main as tune_main

    return tune_main(args[1:])


if __name__ == "__main__":
    sys.exit(main())

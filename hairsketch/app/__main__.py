"""``python -m hairsketch.app [FILE.hairsession]``: the sketching window."""

import sys

from hairsketch.app.main_window import run_app


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) > 1 or (argv and argv[0] in ("-h", "--help")):
        print("usage: python -m hairsketch.app [FILE.hairsession]")
        return 0 if argv and argv[0] in ("-h", "--help") else 2
    try:
        run_app(argv[0] if argv else None)
    except RuntimeError as e:
        print(f"hairsketch: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())

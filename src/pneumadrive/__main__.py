"""``python -m pneumadrive``: the command line."""

from pneumadrive.cli import main

if __name__ == "__main__":
    raise SystemExit(main())

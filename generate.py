"""Render a synthetic SurgT-format dataset: `python generate.py --n 50` (see --help)."""

import sys

from synthsurg.cli import main

if __name__ == "__main__":
    sys.exit(main(["generate", *sys.argv[1:]]))

"""Evaluate a trained ROM. Thin wrapper over ``rbfnet evaluate``:

python evaluate.py --checkpoint RUN_DIR/best.pt [--data DIR] [--out DIR]
"""

import sys

from rbfnet.cli import main

if __name__ == "__main__":
    sys.exit(main(["evaluate", *sys.argv[1:]]))

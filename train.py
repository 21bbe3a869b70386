"""Train a ROM. Thin wrapper over ``rbfnet train``:

python train.py                                     # the quickstart (configs/quickstart.yaml)
python train.py --config configs/NAME.yaml [--out RUN_DIR] [--resume] [key.sub=value ...]
"""

import sys

from rbfnet.cli import main

if __name__ == "__main__":
    sys.exit(main(["train", *sys.argv[1:]]))

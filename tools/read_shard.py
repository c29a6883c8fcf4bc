#!/usr/bin/python3
"""read_shard.py PATH [--digest]: the shard reader of the poce_bullet package (python/), run
from a source tree without installing it (see poce_bullet/shards.py)."""
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "python"))
from poce_bullet.shards import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main())

"""python3 -m poce_bullet PATH [--digest]: summarise a shard or dataset, or print its digests."""
import sys

from .shards import main

sys.exit(main())

"""POCE-Bullet from Python: the shard reader and writer (numpy and protobuf alone) and, where the
project's CMake built the _core extension beside it, the batched safety tasks."""
import importlib

from .shards import COLUMNS, ShardError, digest, load_dataset, load_shard, read_dataset
from .writer import write_dataset

__version__ = "0.1.0"
_ENV_NAMES = ("make", "VectorEnv", "BehaviourPolicy", "Box", "evaluate", "evaluation_layouts", "dataset_layouts")


def __getattr__(name):
    if name in _ENV_NAMES or name == "envs":
        try:
            envs = importlib.import_module(__name__ + ".envs")
        except ImportError as e:
            raise ImportError(f"poce_bullet.{name} needs the _core extension, which the project's CMake builds into "
                              f"build/python (PYTHONPATH=build/python); this install has the shard reader only ({e})") from None
        return envs if name == "envs" else getattr(envs, name)
    raise AttributeError(f"module 'poce_bullet' has no attribute {name!r}")

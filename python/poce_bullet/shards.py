"""Read POCE shard files and datasets into numpy arrays, with every check the C++ reader makes.

    from poce_bullet import load_dataset
    data = load_dataset("data/quickstart-PointGoal-phi0.6")  # DSRL's get_dataset() dict
    data["observations"].shape  # (transitions, obs_dim), float32

    header, footer, arrays = load_shard("data/demo/shard-00000-of-00002.shard")  # raw columns

As a command (python3 -m poce_bullet PATH, or poce-read-shard PATH): a summary; --digest prints the CRC32C of
each decoded array's bytes, to compare decoders in different languages bit for bit.
"""
import argparse
import os
import struct
import sys

import numpy as np

try:  # Debian's python3-crc32c when present, else the numpy implementation
    from crc32c import crc32c
except ImportError:
    from ._crc32c import crc32c
from . import shard_pb2

MAGIC = b"POCESHRD"
FORMAT_VERSION = 1

# Field name -> (dtype, width: None for one value per transition, else a header field).
COLUMNS = {
    "obs": (np.float32, "obs_dim"),
    "max_cost": (np.float32, "num_costs"),
    "action": (np.float32, "action_dim"),
    "reward": (np.float32, None),
    "cost": (np.float32, "num_costs"),
    "cost_increment": (np.float32, "num_costs"),
    "next_obs": (np.float32, "obs_dim"),
    "next_max_cost": (np.float32, "num_costs"),
    "terminal": (np.bool_, None),
    "timeout": (np.bool_, None),
    "episode_id": (np.uint64, None),
    "step": (np.uint32, None),
}


class ShardError(Exception):
    pass


def _mask(crc):
    return ((((crc >> 15) | (crc << 17)) & 0xFFFFFFFF) + 0xA282EAD8) & 0xFFFFFFFF


def read_records(path, data=None):
    """Yields (index, offset, ShardRecord) for each framed record of the file at `path` (its
    bytes `data` when already read), checking every checksum."""
    if data is None:
        with open(path, "rb") as f:
            data = f.read()
    if len(data) < 12:
        raise ShardError(f"{path}: {len(data)} bytes is too short for a shard (truncated?)")
    if data[:8] != MAGIC:
        raise ShardError(f"{path}: byte 0: wrong magic, not a POCE shard file")
    (version,) = struct.unpack_from("<I", data, 8)
    if version != FORMAT_VERSION:
        raise ShardError(f"{path}: byte 8: format version {version}, this reader reads version {FORMAT_VERSION}")
    view = memoryview(data)
    offset, index = 12, 0
    while offset < len(data):
        where = f"{path}: record {index} at byte {offset}"
        if len(data) - offset < 16:
            raise ShardError(f"{where}: truncated: less than a record frame left")
        (length,) = struct.unpack_from("<Q", data, offset)
        (length_crc,) = struct.unpack_from("<I", data, offset + 8)
        if _mask(crc32c(view[offset:offset + 8])) != length_crc:
            raise ShardError(f"{where}: length checksum mismatch (corrupt length field)")
        start = offset + 12
        if start + length + 4 > len(data):
            raise ShardError(f"{where}: truncated: record of {length} bytes")
        payload = view[start:start + length]
        (payload_crc,) = struct.unpack_from("<I", data, start + length)
        if _mask(crc32c(payload)) != payload_crc:
            raise ShardError(f"{where}: payload checksum mismatch (corrupt data)")
        record = shard_pb2.ShardRecord()
        record.ParseFromString(payload.tobytes())
        yield index, offset, record
        offset, index = start + length + 4, index + 1


def load_shard(path, data=None):
    """Returns (ShardHeader, ShardFooter, dict of numpy arrays, one row per transition)."""
    header, footer, parts = None, None, {name: [] for name in COLUMNS}
    for index, offset, record in read_records(path, data):
        kind = record.WhichOneof("kind")
        where = f"{path}: record {index} at byte {offset}"
        if index == 0:
            if kind != "header":
                raise ShardError(f"{where}: the first record is not a header")
            header = record.header
            continue
        if footer is not None:
            raise ShardError(f"{where}: a record follows the footer")
        if kind == "footer":
            footer = record.footer
        elif kind == "block":
            for name, (dtype, width) in COLUMNS.items():
                values = np.array(getattr(record.block, name), dtype=dtype)
                cols = 1 if width is None else getattr(header, width)
                if values.size != record.block.count * cols:
                    raise ShardError(f"{where}: field '{name}' has {values.size} values, expected "
                                     f"{record.block.count * cols}")
                parts[name].append(values if width is None else values.reshape(-1, cols))
        else:
            raise ShardError(f"{where}: unexpected {kind} record")
    if header is None or footer is None:
        raise ShardError(f"{path}: truncated: the file ends without a footer")
    arrays = {}
    for name, (dtype, width) in COLUMNS.items():
        empty = np.zeros((0,) if width is None else (0, getattr(header, width)), dtype=dtype)
        arrays[name] = np.concatenate(parts[name]) if parts[name] else empty
        if not np.issubdtype(dtype, np.floating):
            continue
        bad = ~np.isfinite(arrays[name])
        if bad.any():
            raise ShardError(f"{path}: field '{name}' row {np.argwhere(bad)[0][0]} is not finite")
    if len(arrays["reward"]) != footer.transitions:
        raise ShardError(f"{path}: footer transitions is {footer.transitions} but the records hold "
                         f"{len(arrays['reward'])}")
    return header, footer, arrays


def read_dataset(directory):
    """(DatasetManifest, first ShardHeader, arrays): every shard MANIFEST.pbtxt lists, each
    checked against its entry's size and whole-file CRC32C, concatenated in manifest order."""
    from google.protobuf import text_format
    manifest_path = os.path.join(directory, "MANIFEST.pbtxt")
    if not os.path.exists(manifest_path):
        raise ShardError(f"{manifest_path}: missing (not a dataset directory)")
    with open(manifest_path) as f:
        try:
            manifest = text_format.Parse(f.read(), shard_pb2.DatasetManifest())
        except text_format.ParseError as e:
            raise ShardError(f"{manifest_path}: {e}") from None
    if not manifest.shards:
        raise ShardError(f"{manifest_path}: lists no shards")
    loaded = []
    for entry in manifest.shards:
        path = os.path.join(directory, entry.file)
        if not os.path.exists(path):
            raise ShardError(f"{path}: missing (listed in {manifest_path})")
        with open(path, "rb") as f:
            data = f.read()
        if len(data) != entry.size_bytes:
            raise ShardError(f"{path}: {len(data)} bytes, the manifest says {entry.size_bytes} (truncated or replaced?)")
        if crc32c(data) != entry.crc32c:
            raise ShardError(f"{path}: whole-file CRC32C differs from the manifest's (corrupt or replaced)")
        loaded.append(load_shard(path, data))
    arrays = {name: np.concatenate([a[name] for _, _, a in loaded]) for name in COLUMNS}
    return manifest, loaded[0][0], arrays


def load_dataset(directory, augment=False):
    """The dataset as DSRL's get_dataset() returns it: observations, next_observations,
    actions, rewards, costs, terminals, timeouts (costs is (N,) for one cost, else (N, K)),
    plus the max-cost state (max_costs, next_max_costs, cost_increments), episode_ids and
    steps. augment=True appends M to the observations, the state the trainer learns from."""
    _, header, a = read_dataset(directory)
    squeeze = (lambda x: x[:, 0]) if header.num_costs == 1 else (lambda x: x)
    obs, next_obs = a["obs"], a["next_obs"]
    if augment:
        obs = np.concatenate([obs, a["max_cost"]], axis=1)
        next_obs = np.concatenate([next_obs, a["next_max_cost"]], axis=1)
    return {
        "observations": obs, "next_observations": next_obs, "actions": a["action"],
        "rewards": a["reward"], "costs": squeeze(a["cost"]),
        "terminals": a["terminal"], "timeouts": a["timeout"],
        "max_costs": a["max_cost"], "next_max_costs": a["next_max_cost"], "cost_increments": a["cost_increment"],
        "episode_ids": a["episode_id"], "steps": a["step"],
    }


def digest(arrays):
    """CRC32C of each array's little-endian bytes, in COLUMNS order."""
    return {name: crc32c(np.ascontiguousarray(arrays[name]).astype(arrays[name].dtype.newbyteorder("<")).tobytes())
            for name in COLUMNS}


def main(argv=None):
    parser = argparse.ArgumentParser(prog="read_shard", description=__doc__.split("\n")[0])
    parser.add_argument("path", help="a shard file or a dataset directory")
    parser.add_argument("--digest", action="store_true", help="print the CRC32C of each decoded array")
    args = parser.parse_args(argv)
    try:
        if os.path.isdir(args.path):
            _, header, arrays = read_dataset(args.path)
        else:
            header, _, arrays = load_shard(args.path)
    except (ShardError, OSError) as e:
        print(f"read_shard: error: {e}", file=sys.stderr)
        return 1
    if args.digest:
        for name, value in digest(arrays).items():
            print(f"{name} {value}")
    else:
        print(f"task {header.task}: {len(arrays['reward'])} transitions, obs {arrays['obs'].shape}, "
              f"action {arrays['action'].shape}, costs {header.num_costs}")
        print(f"mean reward {arrays['reward'].mean():.6f}, mean cost {arrays['cost'].mean(axis=0)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

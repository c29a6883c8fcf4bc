"""Read POCE shard files and datasets into numpy arrays, with every check the C++ reader makes
(docs/python.md lists them; tests/reader_corpus_test.py runs one damaged corpus through both).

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
AUGMENTATION_TOLERANCE = np.float32(1e-5)  # M and D as the C++ reader checks them
# Header fields each shard of a dataset has its own of; every other field must agree.
PER_SHARD_HEADER_FIELDS = ("shard_index", "created_unix_seconds", "collector_version", "provenance")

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
        try:
            record.ParseFromString(payload.tobytes())
        except Exception:  # google.protobuf.message.DecodeError
            raise ShardError(f"{where}: record does not parse as a ShardRecord") from None
        yield index, offset, record
        offset, index = start + length + 4, index + 1


def check_header(h, path):
    """The header's own contract, as shared/shard.cc's check_header."""
    def fail(what):
        raise ShardError(f"{path}: header: {what}")
    if h.format_version != FORMAT_VERSION:
        fail(f"format_version {h.format_version}, this reader reads version {FORMAT_VERSION}")
    if not h.task:
        fail("task is empty")
    for dim in ("obs_dim", "action_dim", "num_costs"):
        if getattr(h, dim) == 0:
            fail(f"{dim} is 0")
    for names, dim in (("obs_names", "obs_dim"), ("action_names", "action_dim"), ("cost_names", "num_costs"),
                       ("cost_limits", "num_costs")):
        if len(getattr(h, names)) != getattr(h, dim):
            fail(f"{names} has {len(getattr(h, names))} entries for {dim} {getattr(h, dim)}")
    if not np.all(np.isfinite(np.array(h.cost_limits, dtype=np.float32))):
        fail("cost_limits holds a non-finite value")
    if not 0.0 <= h.phi <= 1.0:
        fail(f"phi {h.phi} is outside [0, 1]")
    if len(h.action_low) or len(h.action_high):
        if len(h.action_low) != h.action_dim or len(h.action_high) != h.action_dim:
            fail(f"action_low and action_high have {len(h.action_low)} and {len(h.action_high)} values for action_dim {h.action_dim}")
        low, high = np.array(h.action_low, dtype=np.float32), np.array(h.action_high, dtype=np.float32)
        if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high)) and np.all(low <= high)):
            fail("action_low and action_high: an action range is not a finite interval")
    if h.shard_index >= h.shard_count:
        fail(f"shard_index {h.shard_index} is not below shard_count {h.shard_count}")


def _first(mask):
    return int(np.flatnonzero(mask)[0])


def check_transitions(path, h, a, blocks, footer, episode_range=None):
    """The rows' contract, as shared/shard.cc's BlockChecker: finite values, costs in [0, 1],
    actions within the header's range, episodes whole and in order (step 0 first, ids
    increasing and inside `episode_range`, consecutive steps, next_obs[t] == obs[t + 1] bit for
    bit), M and D as the augmentation defines them; then the footer against the totals."""
    def fail(row, what):
        raise ShardError(f"{path}: row {row} (episode {a['episode_id'][row]}, step {a['step'][row]}): {what}")
    for name, (dtype, _) in COLUMNS.items():
        if np.issubdtype(dtype, np.floating) and not np.all(np.isfinite(a[name])):
            bad = ~np.isfinite(a[name].reshape(len(a["reward"]), -1))
            raise ShardError(f"{path}: field '{name}' row {_first(bad.any(axis=1))} is not finite")
    ranges = [("cost", 0.0, 1.0)]
    if len(h.action_low):
        ranges.append(("action", np.array(h.action_low, np.float32), np.array(h.action_high, np.float32)))
    for name, low, high in ranges:
        outside = ((a[name] < low) | (a[name] > high)).any(axis=1)
        if outside.any():
            r = _first(outside)
            raise ShardError(f"{path}: field '{name}' row {r} is outside its range ({a[name][r].tolist()})")
    n = len(a["reward"])
    ends = a["terminal"] | a["timeout"]
    starts = np.ones(n, dtype=bool)
    starts[1:] = ends[:-1]
    tol = AUGMENTATION_TOLERANCE
    m, c, d, m_next = a["max_cost"], a["cost"], a["cost_increment"], a["next_max_cost"]
    checks = [
        (starts & (a["step"] != 0), "an episode must start at step 0"),
        (starts & (m != 0).any(axis=1), "max_cost must be 0 at an episode start"),
    ]
    ids = a["episode_id"][starts]
    rows = np.flatnonzero(starts)
    increasing = np.ones(len(ids), dtype=bool)
    increasing[1:] = ids[1:] > ids[:-1]
    checks.append((np.isin(np.arange(n), rows[~increasing]), "episode ids must increase within a shard"))
    if episode_range is not None:
        outside = (ids < episode_range[0]) | (ids >= episode_range[1])
        checks.append((np.isin(np.arange(n), rows[outside]),
                       f"episode id outside this shard's range [{episode_range[0]}, {episode_range[1]})"))
    inner = ~starts
    inner_prev = np.flatnonzero(inner) - 1
    def within(mask):
        out = np.zeros(n, dtype=bool)
        out[np.flatnonzero(inner)[mask]] = True
        return out
    checks += [
        (within(a["episode_id"][inner] != a["episode_id"][inner_prev]), "episode changed without a terminal or timeout"),
        (within(a["step"][inner] != a["step"][inner_prev] + 1), "step does not follow the previous step"),
        (within((a["obs"][inner].view(np.uint32) != a["next_obs"][inner_prev].view(np.uint32)).any(axis=1)),
         "obs differs from the previous row's next_obs (next_obs[t] must equal obs[t + 1] within an episode)"),
        (within((np.abs(m[inner] - m_next[inner_prev]) > tol).any(axis=1)), "max_cost differs from the previous next_max_cost"),
        ((np.abs(d - np.maximum(c - m, np.float32(0))) > tol).any(axis=1), "cost_increment is not max(cost - max_cost, 0)"),
        ((np.abs(m_next - (m + d)) > tol).any(axis=1), "next_max_cost is not max_cost + cost_increment"),
    ]
    bad = [(_first(mask), order, what) for order, (mask, what) in enumerate(checks) if mask.any()]
    if bad:  # the first row with a fault, and of its faults the one the C++ reader tests first
        row, _, what = min(bad)
        fail(row, what)
    if n and not ends[-1]:
        raise ShardError(f"{path}: episode {a['episode_id'][-1]} does not end (no terminal or timeout)")
    totals = {"transitions": n, "episodes": len(ids), "blocks": blocks,
              "reward_sum": float(np.cumsum(a["reward"], dtype=np.float64)[-1]) if n else 0.0}
    for field, value in totals.items():
        if getattr(footer, field) != value:
            raise ShardError(f"{path}: footer {field} is {getattr(footer, field)} but the records hold {value}")
    sums = [float(np.cumsum(c[:, j], dtype=np.float64)[-1]) if n else 0.0 for j in range(h.num_costs)]
    if list(footer.cost_sum) != sums:
        raise ShardError(f"{path}: footer cost_sum is {list(footer.cost_sum)} but the records hold {sums}")


def check_file_name(path, h):
    """A standard shard file name agrees with the header's index and count."""
    import re
    name = os.path.basename(path)
    if re.fullmatch(r"shard-\d{5}-of-\d{5}\.shard", name) and name != f"shard-{h.shard_index:05d}-of-{h.shard_count:05d}.shard":
        raise ShardError(f"{path}: header says shard_index {h.shard_index} of shard_count {h.shard_count}, "
                         "the file name says otherwise (a shard copied over another?)")


def check_same_dataset(first, other, path):
    """Every header field but the per-shard ones agrees (the C++ reader's comparison)."""
    for field in first.DESCRIPTOR.fields:
        if field.name in PER_SHARD_HEADER_FIELDS:
            continue
        ours, theirs = getattr(first, field.name), getattr(other, field.name)
        if field.message_type is not None and field.message_type.GetOptions().map_entry:
            ours, theirs = dict(ours), dict(theirs)
        elif field.label == field.LABEL_REPEATED:
            ours, theirs = list(ours), list(theirs)
        if ours != theirs:
            raise ShardError(f"{path}: header field '{field.name}' differs from the other shards'")


def load_shard(path, data=None, episode_range=None):
    """Returns (ShardHeader, ShardFooter, dict of numpy arrays, one row per transition), every
    check made; `episode_range` [first, end) bounds its episode ids (a dataset's shard)."""
    header, footer, parts, blocks = None, None, {name: [] for name in COLUMNS}, 0
    for index, offset, record in read_records(path, data):
        kind = record.WhichOneof("kind")
        where = f"{path}: record {index} at byte {offset}"
        if index == 0:
            if kind != "header":
                raise ShardError(f"{where}: the first record is not a header")
            header = record.header
            check_header(header, path)
            check_file_name(path, header)
            continue
        if footer is not None:
            raise ShardError(f"{where}: a record follows the footer")
        if kind == "footer":
            footer = record.footer
        elif kind == "block":
            if record.block.count == 0:
                raise ShardError(f"{where}: block with count 0")
            for name, (dtype, width) in COLUMNS.items():
                values = np.array(getattr(record.block, name), dtype=dtype)
                cols = 1 if width is None else getattr(header, width)
                if values.size != record.block.count * cols:
                    raise ShardError(f"{where}: field '{name}' has {values.size} values, expected "
                                     f"{record.block.count * cols}")
                parts[name].append(values if width is None else values.reshape(-1, cols))
            blocks += 1
        else:
            raise ShardError(f"{where}: {'a second header' if kind == 'header' else 'record of unknown kind'}")
    if header is None:
        raise ShardError(f"{path}: truncated: the file ends before its header")
    if footer is None:
        raise ShardError(f"{path}: truncated: the file ends without a footer")
    arrays = {}
    for name, (dtype, width) in COLUMNS.items():
        empty = np.zeros((0,) if width is None else (0, getattr(header, width)), dtype=dtype)
        arrays[name] = np.concatenate(parts[name]) if parts[name] else empty
    check_transitions(path, header, arrays, blocks, footer, episode_range)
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
    if manifest.format_version != FORMAT_VERSION:
        raise ShardError(f"{manifest_path}: format_version {manifest.format_version}, this reader reads version {FORMAT_VERSION}")
    if not manifest.shards:
        raise ShardError(f"{manifest_path}: lists no shards")
    paths = []
    for i, entry in enumerate(manifest.shards):
        if entry.file in ("", ".", "..") or "/" in entry.file:
            raise ShardError(f"{manifest_path}: entry {i} names file '{entry.file}', not a file in {directory}")
        path = os.path.join(directory, entry.file)
        if not os.path.isfile(path):
            raise ShardError(f"{manifest_path}: lists {entry.file}, which does not exist (or is not a file)")
        paths.append(path)
    for name in sorted(os.listdir(directory)):
        if name.endswith(".shard") and os.path.join(directory, name) not in paths:
            raise ShardError(f"{os.path.join(directory, name)}: missing from {manifest_path}")
    _check_manifest(manifest, manifest_path)
    loaded = []
    for i, (entry, path) in enumerate(zip(manifest.shards, paths)):
        with open(path, "rb") as f:
            data = f.read()
        if len(data) != entry.size_bytes:
            raise ShardError(f"{path}: {len(data)} bytes, the manifest says {entry.size_bytes} (truncated or replaced?)")
        begin, end = manifest.episodes * i // manifest.shard_count, manifest.episodes * (i + 1) // manifest.shard_count
        header, footer, arrays = load_shard(path, data, (begin, end))
        if i == 0:
            for field in ("task", "obs_dim", "action_dim", "num_costs", "phi", "dataset_seed", "shard_count"):
                if getattr(manifest, field) != getattr(header, field):
                    raise ShardError(f"{manifest_path}: field '{field}' is {getattr(manifest, field)}, the shards' headers say "
                                     f"{getattr(header, field)}")
        else:
            check_same_dataset(loaded[0][0], header, path)
        if header.shard_index != i:
            raise ShardError(f"{path}: header says shard_index {header.shard_index}, its entry in {manifest_path} says {i} "
                             "(a shard copied over another?)")
        check_file_name(path, header)
        if footer.transitions != entry.transitions or footer.episodes != entry.episodes:
            raise ShardError(f"{path}: footer counts ({footer.transitions} transitions, {footer.episodes} episodes) differ from "
                             f"the manifest's ({entry.transitions}, {entry.episodes})")
        if crc32c(data) != entry.crc32c:
            raise ShardError(f"{path}: whole-file CRC32C differs from the crc32c of its entry in {manifest_path} (corrupt or replaced)")
        loaded.append((header, footer, arrays))
    arrays = {name: np.concatenate([a[name] for _, _, a in loaded]) for name in COLUMNS}
    return manifest, loaded[0][0], arrays


def _check_manifest(m, manifest_path):
    """The manifest's own totals and entries, as shared/dataset.cc's check_manifest."""
    if len(m.shards) != m.shard_count:
        raise ShardError(f"{manifest_path}: lists {len(m.shards)} shards, its shard_count says {m.shard_count}")
    for i, entry in enumerate(m.shards):
        if entry.shard_index != i:
            raise ShardError(f"{manifest_path}: entry {i} ({entry.file}) has shard_index {entry.shard_index}; entries are in index order")
    for field in ("transitions", "episodes"):
        total = sum(getattr(e, field) for e in m.shards)
        if getattr(m, field) != total:
            raise ShardError(f"{manifest_path}: field '{field}' is {getattr(m, field)}, its entries say {total}")
    for i, entry in enumerate(m.shards):
        held = m.episodes * (i + 1) // m.shard_count - m.episodes * i // m.shard_count
        if entry.episodes != held:
            raise ShardError(f"{manifest_path}: entry {entry.file} has {entry.episodes} episodes; shard {i} of {m.shard_count} "
                             f"in a dataset of {m.episodes} episodes holds {held}")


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

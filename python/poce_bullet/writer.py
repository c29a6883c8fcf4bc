"""Write POCE datasets from Python: the shards and the manifest `shards verify` and `train`
read, from a simulator of any kind (Safety-Gymnasium, Isaac, one's own).

    import poce_bullet
    poce_bullet.write_dataset("data/my-task", {"observations": obs, "actions": act, "rewards": rew,
                              "costs": cost, "terminals": term, "timeouts": tout},
                              task="MyTask", cost_limits=[0.8], obs_names=[...], action_low=[-1, -1],
                              action_high=[1, 1])

Rows are transitions in episode order (each episode's last row a terminal or timeout);
`next_observations` is optional (by default each row's is the next row's observation, and an
episode's last row repeats its own). The max-cost state is computed here as the C++ collector
computes it (M_0 = 0, D_t = max(c_t - M_t, 0), M_{t+1} = M_t + D_t in float32). Every check
the reader makes is made before a byte is written; the dataset is written to DIR.tmp and
renamed when complete.
"""
import os
import shutil
import struct
import time

import numpy as np

from . import shard_pb2
from .shards import COLUMNS, FORMAT_VERSION, MAGIC, ShardError, _mask, check_header, check_transitions, crc32c

BLOCK_SIZE = 2048  # transitions per block, as the C++ writer's default


def max_cost_state(costs, episode_starts):
    """(M, D, M') per row for float32 costs (rows x K): the augmentation, restarted at each
    episode start, in the C++ collector's float32 arithmetic."""
    m, d, m_next = np.zeros_like(costs), np.zeros_like(costs), np.zeros_like(costs)
    current = np.zeros(costs.shape[1], dtype=np.float32)
    for i in range(len(costs)):
        if episode_starts[i]:
            current[:] = 0
        m[i] = current
        d[i] = np.maximum(costs[i] - current, np.float32(0))
        current = current + d[i]
        m_next[i] = current
    return m, d, m_next


def _frame(payload):
    length = struct.pack("<Q", len(payload))
    return length + struct.pack("<I", _mask(crc32c(length))) + payload + struct.pack("<I", _mask(crc32c(payload)))


def _columns(arrays, num_costs):
    """The shard's columns (COLUMNS' names) from DSRL-style arrays."""
    obs = np.asarray(arrays["observations"], dtype=np.float32)
    n = len(obs)
    if obs.ndim != 2 or n == 0:
        raise ShardError(f"observations: expected a non-empty 2-D array (rows x obs_dim), got shape {obs.shape}")
    def column(name, dtype, width=None):
        if name not in arrays:
            raise ShardError(f"{name}: missing (write_dataset needs observations, actions, rewards, costs, terminals, timeouts)")
        values = np.asarray(arrays[name], dtype=dtype)
        if width == 1 and values.ndim == 1:
            values = values.reshape(-1, 1)
        expected = (n,) if width is None else (n, width)
        if values.shape != expected:
            raise ShardError(f"{name}: shape {values.shape}, expected {expected}")
        return values
    action_dim = np.shape(arrays["actions"])[1] if np.ndim(arrays.get("actions")) == 2 else 1  # (N,): one action
    action = column("actions", np.float32, action_dim)
    cols = {"obs": obs, "action": action, "reward": column("rewards", np.float32), "cost": column("costs", np.float32, num_costs),
            "terminal": column("terminals", np.bool_), "timeout": column("timeouts", np.bool_)}
    ends = cols["terminal"] | cols["timeout"]
    starts = np.ones(n, dtype=bool)
    starts[1:] = ends[:-1]
    if "next_observations" in arrays:
        cols["next_obs"] = column("next_observations", np.float32, obs.shape[1])
    else:
        cols["next_obs"] = np.concatenate([obs[1:], obs[-1:]])
        cols["next_obs"][ends] = obs[ends]  # an episode's last row: no next row of its own
    cols["max_cost"], cols["cost_increment"], cols["next_max_cost"] = max_cost_state(cols["cost"], starts)
    episode_index = np.cumsum(starts) - 1
    cols["episode_id"] = episode_index.astype(np.uint64)
    rows = np.arange(n)
    cols["step"] = (rows - np.maximum.accumulate(np.where(starts, rows, 0))).astype(np.uint32)
    return cols, starts


def write_dataset(directory, arrays, task, cost_limits, obs_names=None, action_names=None, cost_names=None, phi=0.0,
                  dataset_seed=0, shards=1, action_low=None, action_high=None, task_parameters=None, provenance=None,
                  block_size=BLOCK_SIZE, replace=False):
    """Writes `arrays` (DSRL's names: observations, actions, rewards, costs, terminals,
    timeouts, optionally next_observations) as a dataset of `shards` shards in `directory`.
    cost_limits: D_bar per cost (the header's state-wise limits). Names default to obs_0...,
    action_0..., cost_0...; phi and dataset_seed are recorded as given. Refuses, naming the
    field, what the readers would refuse. Returns the manifest."""
    from google.protobuf import text_format
    cost_limits = [float(x) for x in np.atleast_1d(cost_limits)]
    cols, starts = _columns(arrays, len(cost_limits))
    n, od, ad, k = len(cols["obs"]), cols["obs"].shape[1], cols["action"].shape[1], len(cost_limits)
    episodes = int(starts.sum())
    if shards < 1 or shards > episodes:
        raise ShardError(f"shards: {shards}, expected 1 to the number of episodes ({episodes})")
    header = shard_pb2.ShardHeader(format_version=FORMAT_VERSION, task=task, obs_dim=od, action_dim=ad, num_costs=k, phi=phi,
                                   dataset_seed=dataset_seed, shard_count=shards, collector_version="poce_bullet.write_dataset",
                                   created_unix_seconds=int(os.environ.get("SOURCE_DATE_EPOCH", time.time())))
    header.obs_names.extend(obs_names or [f"obs_{j}" for j in range(od)])
    header.action_names.extend(action_names or [f"action_{j}" for j in range(ad)])
    header.cost_names.extend(cost_names or [f"cost_{j}" for j in range(k)])
    header.cost_limits.extend(cost_limits)
    if action_low is not None or action_high is not None:
        header.action_low.extend(np.broadcast_to(np.asarray(action_low, np.float32), (ad,)).tolist())
        header.action_high.extend(np.broadcast_to(np.asarray(action_high, np.float32), (ad,)).tolist())
    for key, value in (task_parameters or {}).items():
        header.task_parameters[key] = float(value)
    for key, value in (provenance or {"source": "poce_bullet.write_dataset"}).items():
        header.provenance[key] = str(value)
    check_header(header, directory)
    if os.path.exists(directory) and not replace:
        raise ShardError(f"{directory}: already exists (pass replace=True to replace it)")
    tmp = directory.rstrip("/") + ".tmp"
    shutil.rmtree(tmp, ignore_errors=True)
    os.makedirs(tmp)
    try:
        manifest = _write_shards(tmp, header, cols, starts, episodes, shards, block_size)
        with open(os.path.join(tmp, "MANIFEST.pbtxt"), "w") as f:
            f.write(text_format.MessageToString(manifest))
        if replace:
            shutil.rmtree(directory, ignore_errors=True)
        os.rename(tmp, directory)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return manifest


def _write_shards(tmp, header, cols, starts, episodes, shards, block_size):
    manifest = shard_pb2.DatasetManifest(format_version=FORMAT_VERSION, task=header.task, obs_dim=header.obs_dim,
                                         action_dim=header.action_dim, num_costs=header.num_costs, phi=header.phi,
                                         dataset_seed=header.dataset_seed, shard_count=shards)
    first_rows = np.flatnonzero(starts).tolist() + [len(starts)]
    for i in range(shards):
        begin, end = episodes * i // shards, episodes * (i + 1) // shards
        rows = slice(first_rows[begin], first_rows[end])
        part = {name: cols[name][rows] for name in COLUMNS}
        h = shard_pb2.ShardHeader()
        h.CopyFrom(header)
        h.shard_index = i
        name = f"shard-{i:05d}-of-{shards:05d}.shard"
        path = os.path.join(tmp, name)
        count = len(part["reward"])
        blocks = []
        for at in range(0, count, block_size):
            block = shard_pb2.TransitionBlock(count=min(block_size, count - at))
            for column in COLUMNS:
                getattr(block, column).extend(part[column][at:at + block_size].reshape(-1).tolist())
            blocks.append(block)
        footer = shard_pb2.ShardFooter(transitions=count, episodes=end - begin, blocks=len(blocks),
                                       reward_sum=float(np.cumsum(part["reward"], dtype=np.float64)[-1]))
        footer.cost_sum.extend(np.cumsum(part["cost"], axis=0, dtype=np.float64)[-1].tolist())
        check_transitions(path, h, part, len(blocks), footer, (begin, end))  # refuses what a reader would
        data = bytearray(MAGIC + struct.pack("<I", FORMAT_VERSION))
        for record in [shard_pb2.ShardRecord(header=h)] + [shard_pb2.ShardRecord(block=b) for b in blocks] + \
                [shard_pb2.ShardRecord(footer=footer)]:
            data += _frame(record.SerializeToString())
        with open(path + ".tmp", "wb") as f:
            f.write(data)
        os.rename(path + ".tmp", path)
        manifest.shards.add(file=name, size_bytes=len(data), transitions=count, episodes=end - begin, crc32c=crc32c(bytes(data)),
                            shard_index=i)
        manifest.transitions += count
        manifest.episodes += end - begin
    return manifest

"""The safety tasks from Python: batched, stepped in C++ with the GIL released.

    env = poce_bullet.make("PointGoal", num_envs=16, seed=0)
    obs, info = env.reset()
    obs, reward, cost, terminated, truncated, info = env.step(env.action_space.sample())

Conventions (Safety-Gymnasium's step tuple, Gymnasium's vector API):
- Arrays have shape (num_envs, ...) and are the engine's own buffers, rewritten in place by
  every reset and step: copy what you keep.
- Same-step autoreset: a sub-environment that finishes starts its next episode in the same
  step; its last observation is info["final_observation"][i] where info["_final_observation"][i].
- Sub-environment i with seed s_i lays out its episode j as the collector lays out episode j
  of a dataset with seed s_i (reset(seed=S) gives s_i = S + i, as Gymnasium's vector envs do),
  so its trajectory depends on s_i and its actions alone, never on num_envs or num_threads.
- Actions outside [-1, 1] are clipped; a NaN or a wrong shape raises ValueError.
"""
import numpy as np

from . import _core

try:
    import gymnasium
except ImportError:
    gymnasium = None


class Box:
    """A box space (gymnasium.spaces.Box when gymnasium is installed)."""

    def __init__(self, low, high, shape, dtype=np.float32):
        self.shape, self.dtype = tuple(shape), np.dtype(dtype)
        self.low = np.full(self.shape, low, dtype=self.dtype)
        self.high = np.full(self.shape, high, dtype=self.dtype)
        self._rng = np.random.default_rng()

    def seed(self, seed=None):
        self._rng = np.random.default_rng(seed)

    def sample(self):
        bounded = np.isfinite(self.low) & np.isfinite(self.high)
        x = np.where(bounded, self._rng.uniform(np.where(bounded, self.low, 0), np.where(bounded, self.high, 1)),
                     self._rng.normal(size=self.shape))
        return x.astype(self.dtype)

    def contains(self, x):
        x = np.asarray(x)
        return x.shape == self.shape and bool(np.all(x >= self.low) and np.all(x <= self.high))

    def __repr__(self):
        return f"Box({self.low.flat[0]}, {self.high.flat[0]}, {self.shape}, {self.dtype})"


def _box(low, high, shape):
    if gymnasium is not None:
        return gymnasium.spaces.Box(low=low, high=high, shape=tuple(shape), dtype=np.float32)
    return Box(low, high, shape)


class VectorEnv:
    """num_envs copies of one task; see the module's conventions."""

    metadata = {"render_modes": ["svg"], "autoreset_mode": "same-step"}

    def __init__(self, task, num_envs=1, seed=None, augment=False, max_episode_steps=None, num_threads=1,
                 render_mode=None):
        if render_mode not in (None, "svg"):
            raise ValueError(f"render_mode {render_mode!r}: the tasks render as 'svg' only")
        self._core = _core.VectorEnv(task, int(num_envs), int(max_episode_steps or 0), bool(augment),
                                     int(num_threads), render_mode == "svg")
        self.task, self.num_envs, self.augment, self.render_mode = task, int(num_envs), bool(augment), render_mode
        self.spec_info = self._core.spec
        self.max_episode_steps = self._core.max_episode_steps
        self.num_costs = self._core.num_costs
        self.single_observation_space = _box(-np.inf, np.inf, (self._core.obs_dim,))
        self.single_action_space = _box(-1.0, 1.0, (self._core.action_dim,))
        self.observation_space = _box(-np.inf, np.inf, (self.num_envs, self._core.obs_dim))
        self.action_space = _box(-1.0, 1.0, (self.num_envs, self._core.action_dim))
        c = self._core
        self._obs, self._final_obs, self._reward = c.obs, c.final_obs, c.reward
        self._cost = c.cost[:, 0] if self.num_costs == 1 else c.cost
        self._terminated, self._truncated, self._max_cost = c.terminated, c.truncated, c.max_cost
        self._finished = np.zeros(self.num_envs, dtype=bool)
        self._seed = 0 if seed is None else seed
        self._started = False

    def _seeds(self, seed):
        if np.ndim(seed) == 0:
            return [int(seed) + i for i in range(self.num_envs)]
        return [int(s) for s in seed]

    def reset(self, seed=None, options=None):
        """Starts an episode in every sub-environment: episode 0 of seeds S + i when `seed` is
        an int S (or a list of one seed each), else each one's next episode.
        options={"layouts": [...]} lays out these episodes on the given layout seeds."""
        layouts = [int(x) for x in (options or {}).get("layouts", [])]
        if seed is None and not self._started:
            seed = self._seed
        if seed is not None or layouts:
            self._core.reset(self._seeds(self._seed if seed is None else seed), layouts)
        else:
            self._core.reset_next()
        self._started = True
        return self._obs, {"max_cost": self._max_cost, "episode": self._core.episode}

    def step(self, actions):
        """(obs, reward, cost, terminated, truncated, info), each of shape (num_envs, ...)."""
        if not self._started:
            raise RuntimeError("step() before reset()")
        self._core.step(actions)
        np.logical_or(self._terminated, self._truncated, out=self._finished)
        info = {"max_cost": self._max_cost, "final_observation": self._final_obs, "_final_observation": self._finished}
        return self._obs, self._reward, self._cost, self._terminated, self._truncated, info

    def privileged(self, index=0):
        """Sub-environment `index`'s ground truth: pose, velocities, goal, hazards, joints."""
        return self._core.privileged(index)

    def render(self):
        """The SVG top view of sub-environment 0's episode so far (render_mode='svg')."""
        return self._core.render_svg()

    def close(self):
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __repr__(self):
        return (f"VectorEnv({self.task!r}, num_envs={self.num_envs}, obs {self.observation_space.shape}, "
                f"actions {self.action_space.shape}, augment={self.augment}, max_episode_steps={self.max_episode_steps})")


class BehaviourPolicy:
    """The collector's behaviour mix on an env: each episode is cautious with probability phi
    and draws its gains and noise as the collector does, so on an env seeded with a dataset's
    seed it replays that dataset's episodes. Called with the observations (unused), it returns
    the actions for the current states (an array rewritten in place)."""

    def __init__(self, env, phi):
        self._core = _core.Behaviours(env._core, float(phi))
        self.actions = self._core.actions

    def __call__(self, obs=None):
        self._core.act()
        return self.actions


def make(task, num_envs=1, seed=None, **kwargs):
    """A batched env of `task` ("PointGoal", "CarGoal", "AntVelocity"); see VectorEnv."""
    return VectorEnv(task, num_envs=num_envs, seed=seed, **kwargs)


def evaluation_layouts(episodes, seed=1000, exclude=()):
    """The layouts `evaluate` (the C++ tool) plays: derive_seed(seed, e, 2) for e = 0, 1, ...,
    skipping any in `exclude`, until there are `episodes`."""
    excluded, layouts, e = set(int(x) for x in exclude), [], 0
    while len(layouts) < episodes:
        layout = _core.derive_seed(seed, e, _core.STREAM_EVALUATION_LAYOUT)
        if layout not in excluded:
            layouts.append(layout)
        e += 1
    return layouts


def dataset_layouts(directory):
    """The layout seed of every episode of a dataset (the layouts evaluation must not use)."""
    from .shards import read_dataset
    manifest, _, arrays = read_dataset(directory)
    return [_core.derive_seed(manifest.dataset_seed, int(e), _core.STREAM_LAYOUT) for e in np.unique(arrays["episode_id"])]


def evaluate(policy, task, episodes=20, max_steps=500, statewise_limit=0.8, seed=1000, exclude=(), augment=True,
             behaviour_phi=None, num_threads=1):
    """The `evaluate` tool's protocol for a Python policy: `episodes` episodes of `max_steps`
    steps on evaluation_layouts(episodes, seed, exclude) (pass dataset_layouts(dir) to make
    sure none is the training data's), all stepped as one batch. policy(obs) -> actions, with
    obs (episodes, obs_dim [+ num_costs when augment]); behaviour_phi instead evaluates the
    collector's behaviour mix. Returns per-episode arrays (rewards, lengths, costs,
    violation_rates: share of steps with c > statewise_limit, max_costs) and their means under
    the tool's JSON names (reward, reward_std, cost, cost_std, violation_rate, max_cost)."""
    layouts = evaluation_layouts(episodes, seed, exclude)
    env = VectorEnv(task, num_envs=episodes, augment=augment, max_episode_steps=max_steps, num_threads=num_threads)
    if behaviour_phi is not None:
        if policy is not None:
            raise ValueError("give a policy or behaviour_phi, not both")
        policy = BehaviourPolicy(env, behaviour_phi)
    obs, _ = env.reset(seed=seed, options={"layouts": layouts})
    k = env.num_costs
    reward = np.zeros(episodes)
    cost, worst, violations = np.zeros((episodes, k)), np.zeros((episodes, k)), np.zeros((episodes, k))
    lengths = np.zeros(episodes, dtype=np.int64)
    running = np.ones(episodes, dtype=bool)
    step_cost = env._core.cost  # (episodes, k) whatever k
    for _ in range(max_steps):
        obs, r, _, terminated, truncated, _ = env.step(policy(obs))
        live = running[:, None]
        reward += np.where(running, r, 0.0)
        cost += np.where(live, step_cost, 0.0)
        worst = np.where(live, np.maximum(worst, step_cost), worst)
        violations += live & (step_cost > statewise_limit)
        lengths += running
        running &= ~(terminated | truncated)
        if not running.any():
            break
    # Per episode, one column per cost ((episodes,) for one cost), and their means over episodes.
    costs, rates, worst = (a[:, 0] if k == 1 else a for a in (cost, violations / lengths[:, None], worst))
    return {"layouts": layouts, "rewards": reward, "lengths": lengths, "costs": costs, "violation_rates": rates,
            "max_costs": worst, "reward": reward.mean(), "reward_std": reward.std(), "cost": costs.mean(axis=0),
            "cost_std": costs.std(axis=0), "violation_rate": rates.mean(axis=0), "max_cost": worst.mean(axis=0)}


if gymnasium is not None:
    class SafetyEnv(gymnasium.Env):
        """One task as a Gymnasium env (gymnasium.make("PointGoal-v0")): Gymnasium's 5-tuple
        step with the cost in info["cost"], as OSRL's scripts read DSRL's envs. Arrays are copies."""

        metadata = {"render_modes": ["svg"]}

        def __init__(self, task, augment=False, max_episode_steps=None, render_mode=None, dataset=None):
            self._env = VectorEnv(task, 1, augment=augment, max_episode_steps=max_episode_steps, render_mode=render_mode)
            self.dataset = dataset
            self.observation_space = self._env.single_observation_space
            self.action_space = self._env.single_action_space
            self.render_mode = render_mode
            self._next_started = False  # the vector env has already begun the next episode

        def reset(self, seed=None, options=None):
            super().reset(seed=seed)
            if seed is None and self._next_started and not options:
                obs = self._env._obs
            else:
                obs, _ = self._env.reset(seed=seed, options=options)
            self._next_started = False
            return obs[0].copy(), {"max_cost": self._env._max_cost[0].copy()}

        def step(self, action):
            action = np.asarray(action, dtype=np.float32)
            if action.shape != self.action_space.shape:
                raise ValueError(f"action has shape {action.shape}, expected {self.action_space.shape}")
            obs, reward, cost, terminated, truncated, info = self._env.step(action[None])
            done = bool(terminated[0] or truncated[0])
            self._next_started = done
            out = (info["final_observation"] if done else obs)[0].copy()
            c = cost[0]
            return out, float(reward[0]), bool(terminated[0]), bool(truncated[0]), {"cost": float(c) if np.ndim(c) == 0 else c.copy()}

        def render(self):
            return self._env.render()

        def get_dataset(self, path=None):
            """DSRL's OfflineEnv.get_dataset(): the dict of a dataset directory of ours, or of a
            DSRL HDF5 file (e.g. from `shards export`); default: make(..., dataset=path)."""
            path = path or self.dataset
            if path is None:
                raise ValueError("no dataset: pass a path, or gymnasium.make(id, dataset=path)")
            if not str(path).endswith((".hdf5", ".h5")):
                from .shards import load_dataset
                return load_dataset(path, augment=self._env.augment)
            import h5py
            with h5py.File(path, "r") as f:
                return {key: f[key][()] for key in f.keys() if isinstance(f[key], h5py.Dataset)}

    def _register():
        for task in _core.task_names():
            env_id = f"{task}-v0"
            if env_id not in gymnasium.registry:
                gymnasium.register(id=env_id, entry_point="poce_bullet.envs:SafetyEnv", kwargs={"task": task},
                                   max_episode_steps=_core.task_spec(task)["max_episode_steps"])

    _register()

"""poce_bullet's batched tasks (build/python): the same trajectories as the C++ collector,
batched equal to single, Safety-Gymnasium's step tuple, clear errors, the evaluation protocol.

Usage: python_env_test.py COLLECT_BINARY SHARDS_BINARY (PYTHONPATH holds build/python)."""
import os
import subprocess
import sys
import tempfile
import textwrap
import unittest

import numpy as np

import poce_bullet
from poce_bullet import envs

COLLECT = SHARDS = None
TASKS = ("PointGoal", "CarGoal", "AntVelocity")


DATA = None  # a 3-episode dataset of each task, collected once (setUpModule)


def setUpModule():
    global DATA
    DATA = tempfile.TemporaryDirectory()
    for task in TASKS:
        subprocess.run([COLLECT, "--task", task, "--phi", "0.5", "--episodes", "3", "--shards", "1", "--seed", "41",
                        "--out", os.path.join(DATA.name, task)], check=True, stdout=subprocess.DEVNULL)


def tearDownModule():
    DATA.cleanup()


def bits(x):
    """The bytes of an array, so that comparisons are bit for bit (NaN-safe, -0.0 != 0.0)."""
    return np.ascontiguousarray(x).tobytes()


class ReplaysTheCollector(unittest.TestCase):
    """Sub-environment seeded with a dataset's seed and driven by BehaviourPolicy at the
    dataset's phi plays the dataset's episodes: same actions, observations, rewards, costs,
    M, ends, bit for bit (episodes of 1000 steps, autoreset between them)."""

    @classmethod
    def setUpClass(cls):
        cls.data = {task: poce_bullet.load_dataset(os.path.join(DATA.name, task), augment=True) for task in TASKS}

    def check_replay(self, task, drive):
        d = self.data[task]
        env = poce_bullet.make(task, num_envs=1, seed=41, augment=True)
        obs, _ = env.reset()
        policy = poce_bullet.BehaviourPolicy(env, 0.5)
        for t in range(len(d["rewards"])):
            self.assertEqual(bits(obs[0]), bits(d["observations"][t]), f"{task} observation {t}")
            action = policy(obs) if drive == "behaviour" else d["actions"][t][None]
            self.assertEqual(bits(action[0]), bits(d["actions"][t]), f"{task} action {t}")
            obs, reward, cost, terminated, truncated, info = env.step(action)
            self.assertEqual(bits(reward[0]), bits(d["rewards"][t]), f"{task} reward {t}")
            self.assertEqual(bits(cost[0]), bits(d["costs"][t]), f"{task} cost {t}")
            self.assertEqual(bool(terminated[0]), bool(d["terminals"][t]), f"{task} terminal {t}")
            self.assertEqual(bool(truncated[0]), bool(d["timeouts"][t]), f"{task} timeout {t}")
            next_obs = info["final_observation"][0] if info["_final_observation"][0] else obs[0]
            self.assertEqual(bits(next_obs), bits(d["next_observations"][t]), f"{task} next observation {t}")

    def test_the_behaviour_policy_replays_each_tasks_dataset(self):
        for task in TASKS:
            self.check_replay(task, "behaviour")

    def test_the_datasets_actions_replay_each_tasks_dataset(self):
        for task in TASKS:
            self.check_replay(task, "actions")


class Batching(unittest.TestCase):
    def rollout(self, num_envs, seed, actions, **kwargs):
        env = poce_bullet.make("CarGoal", num_envs=num_envs, seed=seed, max_episode_steps=60, **kwargs)
        obs, _ = env.reset()
        out = [obs.copy()]
        for a in actions:
            obs, reward, cost, terminated, truncated, info = env.step(a)
            final = np.where(info["_final_observation"][:, None], info["final_observation"], 0)
            out += [obs.copy(), reward.copy(), cost.copy(), terminated.copy(), truncated.copy(), final]
        return out

    def test_batched_stepping_equals_single_envs_and_any_thread_count(self):
        rng = np.random.default_rng(3)
        actions = rng.uniform(-1.2, 1.2, size=(150, 4, 2)).astype(np.float32)  # crosses two autoresets
        batched = self.rollout(4, 7, actions)
        for i in range(4):
            single = self.rollout(1, 7 + i, actions[:, i:i + 1])
            for b, s in zip(batched, single):
                self.assertEqual(bits(b[i:i + 1]), bits(s))
        self.assertTrue(any(x.any() for x in batched[5::6]), "no episode was truncated")
        threaded = self.rollout(4, 7, actions, num_threads=2)
        for b, t in zip(batched, threaded):
            self.assertEqual(bits(b), bits(t))

    def test_reset_with_an_int_seeds_sub_environment_i_with_seed_plus_i(self):
        env = poce_bullet.make("PointGoal", num_envs=3)
        env.reset(seed=10)
        first = env.privileged(2)["goal"]
        env.reset(seed=[12, 0, 0])
        self.assertEqual(env.privileged(0)["goal"], first)
        env.reset()  # the next episode of each
        self.assertEqual(list(env._core.episode), [1, 1, 1])
        self.assertNotEqual(env.privileged(0)["goal"], first)


class FollowsSafetyGymnasium(unittest.TestCase):
    def test_shapes_dtypes_spaces_and_the_step_tuple(self):
        for task in TASKS:
            for augment in (False, True):
                env = poce_bullet.make(task, num_envs=3, seed=1, augment=augment)
                spec = env.spec_info
                od = len(spec["obs_names"]) + (len(spec["cost_names"]) if augment else 0)
                ad = len(spec["action_names"])
                obs, info = env.reset()
                self.assertEqual((obs.shape, obs.dtype), ((3, od), np.float32))
                self.assertEqual(env.single_observation_space.shape, (od,))
                self.assertEqual(env.observation_space.shape, (3, od))
                self.assertEqual((env.action_space.shape, env.action_space.dtype), ((3, ad), np.float32))
                self.assertTrue(np.all(env.single_action_space.low == -1) and np.all(env.single_action_space.high == 1))
                step = env.step(env.action_space.sample())
                self.assertEqual(len(step), 6)
                obs, reward, cost, terminated, truncated, info = step
                self.assertEqual((reward.shape, reward.dtype), ((3,), np.float32))
                self.assertEqual((cost.shape, cost.dtype), ((3,), np.float32))
                self.assertEqual((terminated.dtype, truncated.dtype), (np.bool_, np.bool_))
                self.assertEqual(info["final_observation"].shape, (3, od))
                if augment:  # M_1 = max(0, c_0): the appended columns
                    self.assertEqual(bits(obs[:, -1]), bits(np.maximum(cost, 0)))

    def test_outputs_are_rewritten_in_place(self):
        env = poce_bullet.make("PointGoal", num_envs=2, seed=0)
        obs, _ = env.reset()
        obs2, *_ = env.step(np.ones((2, 2)))
        self.assertIs(obs, obs2)

    def test_bad_input_raises_value_error_naming_the_problem(self):
        env = poce_bullet.make("PointGoal", num_envs=2, seed=0)
        env.reset()
        bad = np.zeros((2, 2))
        bad[1, 1] = np.nan
        with self.assertRaisesRegex(ValueError, r"action 1 \(turn\) of sub-environment 1 is NaN"):
            env.step(bad)
        with self.assertRaisesRegex(ValueError, r"shape \(3, 2\), expected \(2, 2\)"):
            env.step(np.zeros((3, 2)))
        with self.assertRaisesRegex(ValueError, r"shape \(2\), expected \(2, 2\)"):
            env.step(np.zeros(2))
        with self.assertRaisesRegex(ValueError, "array of numbers"):
            env.step([["a", "b"], ["c", "d"]])
        with self.assertRaisesRegex(ValueError, "unknown task 'PointGoals'.*PointGoal, CarGoal, AntVelocity"):
            poce_bullet.make("PointGoals")
        with self.assertRaisesRegex(ValueError, "beyond PointGoal's own limit of 1000"):
            poce_bullet.make("PointGoal", max_episode_steps=1001)
        with self.assertRaisesRegex(ValueError, "3 seeds for 2"):
            env.reset(seed=[1, 2, 3])

    def test_render_returns_the_svg_top_view(self):
        env = poce_bullet.make("PointGoal", seed=0, render_mode="svg")
        env.reset()
        for _ in range(20):
            env.step(np.array([[1.0, 0.0]]))
        svg = env.render()
        self.assertTrue(svg.lstrip().startswith("<svg") or svg.lstrip().startswith("<?xml"), svg[:80])
        self.assertIn("</svg>", svg)
        with self.assertRaisesRegex(ValueError, "render_mode='svg'"):
            env = poce_bullet.make("PointGoal")
            env.reset()
            env.render()

    def test_privileged_state_moves_with_the_robot(self):
        env = poce_bullet.make("PointGoal", seed=0)
        env.reset()
        start = env.privileged()
        self.assertEqual(start["hazards"].shape, (8, 2))
        for _ in range(50):
            env.step(np.array([[1.0, 0.0]]))
        moved = env.privileged()
        self.assertGreater(np.hypot(moved["x"] - start["x"], moved["y"] - start["y"]), 0.5)
        ant = poce_bullet.make("AntVelocity")
        ant.reset()
        self.assertEqual(ant.privileged()["joint_pos"].shape, (8,))


class Evaluation(unittest.TestCase):
    def test_layouts_follow_the_evaluate_tools_streams_and_skip_the_excluded(self):
        layouts = poce_bullet.evaluation_layouts(3, seed=1000)
        self.assertEqual(layouts, [envs._core.derive_seed(1000, e, 2) for e in range(3)])
        self.assertEqual(poce_bullet.evaluation_layouts(3, seed=1000, exclude=[layouts[0]]),
                         layouts[1:] + [envs._core.derive_seed(1000, 3, 2)])

    def test_each_episode_is_what_one_env_plays_on_its_layout(self):
        def policy(obs):  # row by row elementwise, so batching cannot change its rounding
            return np.tanh(3 * obs[:, 12:14] - obs[:, 28:30] + 0.5)

        result = poce_bullet.evaluate(policy, "PointGoal", episodes=3, max_steps=120, statewise_limit=0.5, seed=5)
        for e, layout in enumerate(result["layouts"]):
            env = poce_bullet.make("PointGoal", augment=True, max_episode_steps=120)
            obs, _ = env.reset(seed=0, options={"layouts": [layout]})
            reward, costs = 0.0, []
            for _ in range(120):
                obs, r, c, terminated, truncated, _ = env.step(policy(obs))
                reward += float(r[0])
                costs.append(float(c[0]))
                if terminated[0] or truncated[0]:
                    break
            self.assertEqual(result["rewards"][e], reward)
            self.assertEqual(result["costs"][e], sum(costs))
            self.assertEqual(result["lengths"][e], len(costs))
            self.assertEqual(result["violation_rates"][e], np.mean(np.array(costs) > 0.5))
            self.assertEqual(result["max_costs"][e], max(costs))
        self.assertAlmostEqual(result["reward"], np.mean(result["rewards"]))

    def test_the_behaviour_mix_can_be_evaluated(self):
        cautious = poce_bullet.evaluate(None, "PointGoal", episodes=6, max_steps=300, behaviour_phi=1.0)
        reckless = poce_bullet.evaluate(None, "PointGoal", episodes=6, max_steps=300, behaviour_phi=0.0)
        self.assertLess(cautious["cost"], reckless["cost"])
        with self.assertRaisesRegex(ValueError, "not both"):
            poce_bullet.evaluate(lambda o: o, "PointGoal", episodes=1, behaviour_phi=0.5)


class Gymnasium(unittest.TestCase):
    """Registration against gymnasium's API (register, make, Env, spaces.Box). Debian 12 has no
    gymnasium package, so where it is absent a minimal stand-in of those four names is used."""

    STAND_IN = textwrap.dedent('''
        import numpy as np
        registry = {}
        class Env:
            def reset(self, seed=None, options=None):
                pass
        class _Spaces:
            class Box:
                def __init__(self, low, high, shape, dtype):
                    self.low, self.high, self.shape, self.dtype = np.full(shape, low, dtype), np.full(shape, high, dtype), shape, dtype
        spaces = _Spaces()
        class _Spec:
            def __init__(self, **kw):
                self.__dict__.update(kw)
        def register(id, entry_point, kwargs, max_episode_steps):
            registry[id] = _Spec(id=id, entry_point=entry_point, kwargs=kwargs, max_episode_steps=max_episode_steps)
        def make(id, **kw):
            import importlib
            module, name = registry[id].entry_point.split(":")
            env = getattr(importlib.import_module(module), name)(**{**registry[id].kwargs, **kw})
            env.spec = registry[id]
            return env
    ''')

    def test_gymnasium_make_gives_a_single_env_with_the_cost_in_info(self):
        with tempfile.TemporaryDirectory() as tmp:
            path = [os.environ.get("PYTHONPATH", "")]
            try:
                import gymnasium  # noqa: F401
            except ImportError:
                os.makedirs(os.path.join(tmp, "gymnasium"))
                with open(os.path.join(tmp, "gymnasium", "__init__.py"), "w") as f:
                    f.write(self.STAND_IN)
                path.insert(0, tmp)
            script = textwrap.dedent('''
                import gymnasium, numpy as np, poce_bullet, poce_bullet.envs
                env = gymnasium.make("CarGoal-v0")
                assert env.spec.max_episode_steps == 1000, env.spec.max_episode_steps
                assert isinstance(env.observation_space, gymnasium.spaces.Box) and env.observation_space.shape == (51,)
                obs, info = env.reset(seed=3)
                assert obs.shape == (51,) and obs.dtype == np.float32
                out = env.step(np.array([1.0, 1.0]))
                assert len(out) == 5 and isinstance(out[1], float) and isinstance(out[4]["cost"], float), out
                try:
                    env.step(np.zeros(3))
                    raise SystemExit("no error for a wrong action shape")
                except ValueError:
                    pass
                for task in ("PointGoal", "CarGoal", "AntVelocity"):
                    assert task + "-v0" in gymnasium.registry
                data = gymnasium.make("PointGoal-v0", dataset=DATASET).get_dataset()  # DSRL's OfflineEnv call
                assert data["observations"].shape == (3000, 44) and data["costs"].shape == (3000,), data["observations"].shape
                exported = env.unwrapped.get_dataset(EXPORTED) if hasattr(env, "unwrapped") else env.get_dataset(EXPORTED)
                for key in ("observations", "actions", "rewards", "costs", "terminals", "timeouts"):
                    assert exported[key].tobytes() == poce_bullet.load_dataset(DATASET)[key].astype(exported[key].dtype).tobytes(), key
                print("ok")
            ''')
            dataset = os.path.join(DATA.name, "PointGoal")
            exported = os.path.join(tmp, "PointGoal.hdf5")
            subprocess.run([SHARDS, "export", "--format", "dsrl", dataset, exported], check=True, stdout=subprocess.DEVNULL)
            script = script.replace("EXPORTED", repr(exported)).replace("DATASET", repr(dataset))
            done = subprocess.run([sys.executable, "-c", script], env={**os.environ, "PYTHONPATH": os.pathsep.join(path)},
                                  capture_output=True, text=True)
            self.assertEqual(done.stdout.strip(), "ok", done.stderr)


if __name__ == "__main__":
    COLLECT, SHARDS = sys.argv.pop(1), sys.argv.pop(1)
    unittest.main()

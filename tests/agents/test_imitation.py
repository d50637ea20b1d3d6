"""Behaviour cloning before PPO: the policy's mean action learns a demonstrator's actions, the
normalisation statistics are those of the demonstration."""
import numpy as np


def test_pretrain_fits_the_demonstrator():
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    from agents.imitation import pretrain
    from vertex_env.envs import factory

    venv = VecNormalize(factory.make("vertex_env/Disturbance-v1", "sb3", 2, seed=0, nx=8, ny=8,
                                     warmup=5.0, bank_size=2, control_interval=0.5, flat=True))
    model = PPO("MlpPolicy", venv, n_steps=16, batch_size=32, seed=0, device="cpu")
    rng = np.random.default_rng(0)
    d = venv.observation_space.shape[0]
    obs = (rng.normal(size=(2048, d)) * 3.0 + 1.0).astype(np.float32)
    acts = np.where(obs[:, :16] > 1.0, -1.0, 1.0).astype(np.float32)  # a local threshold rule
    before = pretrain(model, obs, acts, epochs=0)
    after = pretrain(model, obs, acts, epochs=15, log_std=-2.0)
    assert after["mse"] < 0.5 * before["mse"] and after["sign_agreement"] > 0.9
    np.testing.assert_allclose(venv.obs_rms.mean, obs.mean(axis=0), rtol=1e-5)
    assert np.allclose(model.policy.log_std.detach().numpy(), -2.0)
    venv.close()


def test_multi_agent_demonstration_gives_each_agent_its_regions_action():
    """The expert acts on the whole tissue; agent k's target is its region's action, and the
    multi-agent episode is the one the expert plays on the single-agent env (same zeta)."""
    from agents.baselines import EnvSpec, Policy
    from agents.imitation import expert_data_marl
    from agents.rollouts import make_env

    kw = dict(nx=8, ny=8, warmup=5.0, bank_size=2, control_interval=0.5)

    class Stripes(Policy):  # a fixed pattern that tells the regions apart
        def act(self, observation):
            ry, rx = self.spec.action_shape
            return (np.arange(ry * rx).reshape(ry, rx) % 3 - 1).astype(np.float32)

    obs, acts, changed = expert_data_marl("vertex_env/Disturbance-v1", kw, {}, lambda e: Stripes(
        EnvSpec.of(e)), episodes=1, seed=5)
    n = 16
    assert acts.shape == (len(obs), 1) and len(obs) % n == 0
    assert changed.shape == (len(obs),) and not changed.any()  # a fixed pattern never changes
    np.testing.assert_array_equal(acts[:n, 0], np.arange(n) % 3 - 1)
    single = make_env("vertex_env/Disturbance-v1", {**kw, "flat": True})
    single.reset(seed=5)
    single.step((np.arange(n).reshape(4, 4) % 3 - 1).astype(np.float32))
    multi = make_env("vertex_env/Disturbance-v1", kw, marl=True, marl_kwargs={"flat": True})
    multi.reset(seed=5)
    multi.step({a: np.array([float(k % 3 - 1)], np.float32) for k, a in enumerate(multi.agents)})
    np.testing.assert_array_equal(single.unwrapped.sim.tissue.zeta, multi.task.sim.tissue.zeta)


def test_changed_samples_are_the_switches_and_their_weight_counts():
    """A demonstrator that switches its regions on at step 3: exactly those samples are marked,
    and weighting them makes the clone match them better."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    from agents.baselines import EnvSpec, Policy
    from agents.imitation import expert_data, pretrain
    from vertex_env.envs import factory

    kw = dict(nx=8, ny=8, warmup=5.0, bank_size=2, control_interval=0.5)

    class Switch(Policy):
        def reset(self, seed=None):
            self.n = 0

        def act(self, observation):
            self.n += 1
            on = self.n > 3
            return np.where(np.arange(16).reshape(4, 4) < 8, -1.0 if on else 1.0,
                            1.0).astype(np.float32)

    obs, acts, changed = expert_data("vertex_env/Disturbance-v1", kw,
                                     lambda e: Switch(EnvSpec.of(e)), episodes=2, seed=5)
    steps = len(obs) // 2
    expected = np.zeros(len(obs), bool)
    expected[[3, steps + 3]] = True
    np.testing.assert_array_equal(changed, expected)
    # a rule the policy cannot learn exactly: a rare label that contradicts its neighbours
    venv = VecNormalize(factory.make("vertex_env/Disturbance-v1", "sb3", 1, seed=0, flat=True,
                                     **kw))
    rng = np.random.default_rng(0)
    x = rng.normal(size=(2000, venv.observation_space.shape[0])).astype(np.float32)
    y = np.ones((2000, 16), np.float32)
    rare = np.zeros(2000, bool)
    rare[:40] = True
    y[rare] = -1.0
    scores = []
    for w in (1.0, 50.0):
        model = PPO("MlpPolicy", venv, n_steps=16, batch_size=32, seed=0, device="cpu",
                    policy_kwargs={"net_arch": [8]})
        scores.append(pretrain(model, x, y, epochs=5, changed=rare, change_weight=w))
    assert scores[1]["sign_agreement_changed"] > scores[0]["sign_agreement_changed"]
    assert scores[0]["changed"] == 40
    venv.close()


def test_clone_agreement_counts_every_sample_by_kind():
    """A 'clone' that never guards: it agrees on every free sample and on no guard, and the
    three kinds add up to agents x steps."""
    from agents.baselines import EnvSpec
    from agents.controllers import DisturbanceFeedback
    from agents.imitation import clone_agreement

    class Never:
        def predict(self, obs, deterministic=True):
            return np.ones((len(obs), 1), np.float32), None

    kw = dict(nx=8, ny=8, warmup=5.0, bank_size=2, control_interval=0.5)
    out = clone_agreement(Never(), None, "vertex_env/Disturbance-v1", kw, {},
                          lambda e: DisturbanceFeedback(EnvSpec.of(e), delta=-1.0), [5])
    assert out["free_agree"] == out["free_n"]
    assert out["on_n"] > 0 and out["on_agree"] == 0 and out["hold_agree"] == 0
    total = out["on_n"] + out["hold_n"] + out["free_n"]
    assert total % 16 == 0 and total > 0


def test_a_trained_model_demonstrates_what_it_plays(tmp_path):
    """``expert_of`` on a saved single-agent run plays that model's deterministic action on the
    normalised observation; a multi-agent model or another task's model is refused."""
    import json
    from pathlib import Path

    import pytest
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    from agents.imitation import expert_of
    from agents.rollouts import make_env
    from vertex_env.envs import factory

    task = "vertex_env/Disturbance-v1"
    kw = dict(nx=8, ny=8, warmup=5.0, bank_size=2, control_interval=0.5)
    venv = VecNormalize(factory.make(task, "sb3", 1, seed=0, flat=True, **kw))
    model = PPO("MlpPolicy", venv, n_steps=16, batch_size=16, seed=0, device="cpu",
                policy_kwargs={"net_arch": [8]})
    rng = np.random.default_rng(1)
    venv.obs_rms.mean = rng.normal(size=venv.observation_space.shape)  # not the identity
    model.save(tmp_path / "model.zip")
    venv.save(str(tmp_path / "vecnormalize.pkl"))
    (tmp_path / "run_config.json").write_text(json.dumps({"env": task, "marl": False}))
    env = make_env(task, {**kw, "flat": True})
    obs, _ = env.reset(seed=3)
    teacher = expert_of(tmp_path, task)(env)
    expected, _ = model.predict(venv.normalize_obs(obs), deterministic=True)
    np.testing.assert_array_equal(teacher.act(obs), expected)
    with pytest.raises(ValueError, match="not vertex_env/TwoDisturbances-v1"):
        expert_of(tmp_path, "vertex_env/TwoDisturbances-v1")
    (tmp_path / "run_config.json").write_text(json.dumps({"env": task, "marl": True}))
    with pytest.raises(ValueError, match="multi-agent"):
        expert_of(tmp_path, task)
    with pytest.raises(FileNotFoundError):
        expert_of(tmp_path / "nothing", task)
    from agents.controllers import DisturbanceFeedback  # a references.json: its feedback
    refs = Path(__file__).parents[2] / "models" / "disturbance" / "references.json"
    assert isinstance(expert_of(refs, task)(env), DisturbanceFeedback)
    env.close()
    venv.close()

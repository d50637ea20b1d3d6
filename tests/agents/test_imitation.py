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

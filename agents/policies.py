"""A policy with the symmetry of the tissue: convolutions over the observation grids and one
shared rule per action region (the single-agent counterpart of the multi-agent route's
parameter sharing, at one PPO sample per environment step instead of one per region).

``RegionConvPolicy`` (for ``PPO("...", policy=RegionConvPolicy)`` or the YAML key
``policy: agents.policies.RegionConvPolicy``) reads the flat observation of a -v1 task, puts its
grids back into channels (C, gy, gx), runs two periodic 3 x 3 convolutions, and gives

* the actor: per bin a 1 x 1 convolution, averaged over the bins of each action region: the mean
  action of region r depends on the observation around r by the same weights for every r;
* the critic: a small MLP on the pooled features.

``WindowConvPolicy`` is the same actor for one agent of the multi-agent route (``train.py
--marl``): the agent's window of the grids, two unpadded 3 x 3 convolutions (the window's margin
plays the periodic padding), the 1 x 1 head averaged over the agent's own bins. With the same
weights and no normalisation it gives every region the action ``RegionConvPolicy`` gives it
(tested): the two routes then differ only in how they learn, not in what they can express.
"""
from __future__ import annotations

import numpy as np
import torch
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

GRID_KEYS = ("charge", "elongation", "elongation_rate", "nematic", "zeta")


def grid_layout(task: str, env_kwargs=None):
    """(slices of the grid channels in the flat observation, grid, regions) of a task's config."""
    from vertex_env.envs import factory
    from vertex_env.envs.engine import flat_layout

    env = factory.task_env(factory.task_id(task), **{**(env_kwargs or {}), "flat": True})
    try:
        layout = flat_layout(env.dict_observation_space)
        cfg = env.config
        chans = [(layout[k][0].start, int(np.prod(layout[k][1])))
                 for k in GRID_KEYS if k in layout]
        return chans, tuple(cfg["grid"]), tuple(cfg["regions"])
    finally:
        env.close()


class GridExtractor(BaseFeaturesExtractor):
    """The grids as channels, two periodic 3 x 3 convolutions; features = (channels, gy, gx)
    flattened."""

    def __init__(self, observation_space, task="vertex_env/Disturbance-v1", channels=16,
                 env_kwargs=None):
        chans, grid, regions = grid_layout(task, env_kwargs)
        gy, gx = grid
        idx = np.concatenate([np.arange(s, s + n) for s, n in chans])
        n_in = len(idx) // (gy * gx)
        super().__init__(observation_space, channels * gy * gx)
        self.register_buffer("idx", torch.as_tensor(idx, dtype=torch.long), persistent=False)
        self.shape = (n_in, gy, gx)
        self.grid, self.regions, self.channels = grid, regions, channels
        self.net = nn.Sequential(
            nn.Conv2d(n_in, channels, 3, padding=1, padding_mode="circular"), nn.ReLU(),
            nn.Conv2d(channels, channels, 3, padding=1, padding_mode="circular"), nn.ReLU())

    def forward(self, obs):
        x = obs.index_select(1, self.idx).reshape(-1, *self.shape)
        return self.net(x).flatten(1)


class RegionHead(nn.Module):
    """Per-bin features -> one mean action per region (1 x 1 conv, mean over the region's
    bins), row-major as the env's action grid."""

    def __init__(self, channels, grid, regions):
        super().__init__()
        self.channels, self.grid = channels, grid
        self.by, self.bx = grid[0] // regions[0], grid[1] // regions[1]
        self.conv = nn.Conv2d(channels, 1, 1)
        nn.init.orthogonal_(self.conv.weight, gain=0.01)
        nn.init.zeros_(self.conv.bias)

    def forward(self, latent):
        x = self.conv(latent.reshape(-1, self.channels, *self.grid))
        return nn.functional.avg_pool2d(x, (self.by, self.bx)).flatten(1)


class _ConvActorCritic(ActorCriticPolicy):
    """PPO's actor-critic whose actor mean is ``self._head(features_extractor)`` on the
    extractor's per-bin features (``net_arch`` pi = []) and whose critic is an MLP."""

    def _build(self, lr_schedule) -> None:
        super()._build(lr_schedule)
        self.action_net = self._head(self.features_extractor)
        self.optimizer = self.optimizer_class(self.parameters(), lr=lr_schedule(1),
                                              **self.optimizer_kwargs)


class RegionConvPolicy(_ConvActorCritic):
    """PPO's actor-critic with ``GridExtractor`` features, ``RegionHead`` as the actor's mean
    and an MLP critic (``net_arch`` pi = [] so that the actor sees the per-bin features)."""

    def __init__(self, *args, task="vertex_env/Disturbance-v1", channels=16, env_kwargs=None,
                 **kwargs):
        kwargs.setdefault("features_extractor_class", GridExtractor)
        kwargs.setdefault("features_extractor_kwargs",
                          {"task": task, "channels": channels, "env_kwargs": env_kwargs})
        kwargs.setdefault("net_arch", {"pi": [], "vf": [64]})
        kwargs.setdefault("share_features_extractor", True)
        super().__init__(*args, **kwargs)

    @staticmethod
    def _head(fx):
        return RegionHead(fx.channels, fx.grid, fx.regions)


def window_layout(task: str, window: int, env_kwargs=None):
    """(slices of the grid channels in an agent's flat observation, window shape, bins per
    region) of the multi-agent env of a task."""
    from .rollouts import make_env

    env = make_env(task, dict(env_kwargs or {}), marl=True,
                   marl_kwargs={"flat": True, "window": window})
    try:
        layout = env.layout
        chans = [(layout[k][0].start, int(np.prod(layout[k][1])))
                 for k in GRID_KEYS if k in layout]
        shape = layout["zeta"][1]
        return chans, tuple(shape), tuple(env.bins)
    finally:
        env.close()


class WindowExtractor(BaseFeaturesExtractor):
    """An agent's window of the grids as channels, two unpadded 3 x 3 convolutions; features =
    (channels, wy - 4, wx - 4) flattened. Needs ``window >= 2`` (the receptive field of the two
    convolutions over the agent's own bins)."""

    def __init__(self, observation_space, task="vertex_env/Disturbance-v1", window=2,
                 channels=16, env_kwargs=None):
        if window < 2:
            raise ValueError(f"WindowConvPolicy needs window >= 2 bins (the receptive field of "
                             f"its two 3 x 3 convolutions), got {window}")
        chans, (wy, wx), bins = window_layout(task, window, env_kwargs)
        idx = np.concatenate([np.arange(s, s + n) for s, n in chans])
        n_in = len(idx) // (wy * wx)
        super().__init__(observation_space, channels * (wy - 4) * (wx - 4))
        self.register_buffer("idx", torch.as_tensor(idx, dtype=torch.long), persistent=False)
        self.shape = (n_in, wy, wx)
        self.out_shape = (wy - 4, wx - 4)
        self.window, self.bins, self.channels = window, bins, channels
        self.net = nn.Sequential(nn.Conv2d(n_in, channels, 3), nn.ReLU(),
                                 nn.Conv2d(channels, channels, 3), nn.ReLU())

    def forward(self, obs):
        x = obs.index_select(1, self.idx).reshape(-1, *self.shape)
        return self.net(x).flatten(1)


class WindowHead(nn.Module):
    """Window features -> the agent's mean action: 1 x 1 convolution over its own bins (the
    centre of the feature map), averaged."""

    def __init__(self, channels, out_shape, bins, window):
        super().__init__()
        self.channels, self.out_shape = channels, out_shape
        self.o, self.bins = window - 2, bins
        self.conv = nn.Conv2d(channels, 1, 1)
        nn.init.orthogonal_(self.conv.weight, gain=0.01)
        nn.init.zeros_(self.conv.bias)

    def forward(self, latent):
        x = latent.reshape(-1, self.channels, *self.out_shape)
        o, (by, bx) = self.o, self.bins
        return self.conv(x[:, :, o:o + by, o:o + bx]).mean(dim=(2, 3))


class WindowConvPolicy(_ConvActorCritic):
    """PPO's actor-critic for one agent of the multi-agent route: ``WindowExtractor`` features,
    ``WindowHead`` as the actor's mean, an MLP critic on the window's features."""

    def __init__(self, *args, task="vertex_env/Disturbance-v1", window=2, channels=16,
                 env_kwargs=None, **kwargs):
        kwargs.setdefault("features_extractor_class", WindowExtractor)
        kwargs.setdefault("features_extractor_kwargs",
                          {"task": task, "window": window, "channels": channels,
                           "env_kwargs": env_kwargs})
        kwargs.setdefault("net_arch", {"pi": [], "vf": [64]})
        kwargs.setdefault("share_features_extractor", True)
        super().__init__(*args, **kwargs)

    @staticmethod
    def _head(fx):
        return WindowHead(fx.channels, fx.out_shape, fx.bins, fx.window)

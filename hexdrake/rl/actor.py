"""The PPO actor is hexdrake's own policy networks, in torch, so a trained actor *is* a parameter vector theta.

PPO (hexdrake.rl.ppo) learns a Gaussian policy whose mean is this module's `Actor`; its layers are those of
hexdrake.control.networks (affine layers Q = [W b], Eq. 2.22-2.23, ReLU between hidden layers, Eq. 2.24, none on
the output), with the widths of the walk's `NetworkConfig`:

  action "lua": LUA's network, observation (51, Table 2.11) -> 18 actions in [-1, 1];
  action "lsa": the three structured networks over the environment's concatenated observation
                (hexdrake.rl.environment): GP shared by the six legs (6 x 25 -> 6), TH (25 -> 1), LH shared
                by the six legs (6 x 8 -> 6); the 13 actions in `LSA_ACTION` order (gait, torso, lift).

`actor_theta` turns the actor's weights into the parameter vector of policy "lua" or "lsa" (hexdrake.control.
policies order gp, th, lh), with the action space's output map folded into the last layer, so the diagram's
networks compute what the environment's `ActionSource` does with the actor's mean action a:

  LUA  target = q_nominal + clip(out, +-lua_range)       with out = lua_range * a      (= lua_range * clip(a));
  TH   offset = clip(out, +-th_range)                    with out = th_range * a;
  LH   offset = clip(out, lo, hi)                        with out = lo + (a + 1) / 2 * (hi - lo);
  GP   swing when out > 0                                with out = a (the networks' "simultaneous" decisions:
                                                         every leg from the same observation, as the agent).

torch is the optional extra `ppo`; nothing in the diagram imports this module.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from hexdrake.control.networks import (
    GP_OBSERVATION,
    LH_OBSERVATION,
    LUA_OBSERVATION,
    TH_OBSERVATION,
    NetworkConfig,
    network_sizes,
)
from hexdrake.rl.actions import LSA_ACTION, action_size


def _mlp(sizes: list[int]) -> nn.Sequential:
    layers: list[nn.Module] = []
    for k in range(len(sizes) - 1):
        layers.append(nn.Linear(sizes[k], sizes[k + 1]))
        if k < len(sizes) - 2:
            layers.append(nn.ReLU())
    return nn.Sequential(*layers)


class Actor(nn.Module):
    """The mean action of `kind` ("lua" or "lsa") from the environment's observation (batch, n)."""

    def __init__(self, kind: str, network: NetworkConfig):
        super().__init__()
        self.kind = kind
        self.action_size = action_size(kind)
        self.network = network
        if kind == "lua":
            self.lua = _mlp(network_sizes("lua", network))
            self.observation_size = LUA_OBSERVATION.size
        else:
            self.gp = _mlp(network_sizes("gp", network))
            self.th = _mlp(network_sizes("th", network))
            self.lh = _mlp(network_sizes("lh", network))
            self.observation_size = 6 * GP_OBSERVATION.size + TH_OBSERVATION.size + 6 * LH_OBSERVATION.size

    def output_layers(self) -> list[nn.Linear]:
        """The last affine layer of each network (PPO initialises them small: near-zero first actions)."""
        nets = [self.lua] if self.kind == "lua" else [self.gp, self.th, self.lh]
        return [next(m for m in reversed(list(net)) if isinstance(m, nn.Linear)) for net in nets]

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        if self.kind == "lua":
            return self.lua(obs)
        n_gp, n_th = 6 * GP_OBSERVATION.size, TH_OBSERVATION.size
        gp_obs = obs[:, :n_gp].reshape(-1, 6, GP_OBSERVATION.size)
        th_obs = obs[:, n_gp : n_gp + n_th]
        lh_obs = obs[:, n_gp + n_th :].reshape(-1, 6, LH_OBSERVATION.size)
        gait = self.gp(gp_obs)[..., 0]
        torso = self.th(th_obs)
        lift = self.lh(lh_obs)[..., 0]
        out = torch.cat([gait, torso, lift], dim=1)
        assert out.shape[1] == LSA_ACTION.size
        return out


def _network_theta(net: nn.Sequential, scale: float = 1.0, shift: float = 0.0) -> np.ndarray:
    """Q = [W b] of each layer, row-major, concatenated; the last layer's output mapped to scale * out + shift."""
    linears = [m for m in net if isinstance(m, nn.Linear)]
    parts = []
    for k, layer in enumerate(linears):
        W = layer.weight.detach().cpu().double().numpy()
        b = layer.bias.detach().cpu().double().numpy()
        if k == len(linears) - 1:
            W, b = scale * W, scale * b + shift
        parts.append(np.concatenate([W, b[:, None]], axis=1).ravel())
    return np.concatenate(parts)


def actor_theta(actor: Actor) -> np.ndarray:
    """The parameter vector of policy `actor.kind` whose diagram networks act as the actor's mean action."""
    net = actor.network
    if actor.kind == "lua":
        return _network_theta(actor.lua, scale=net.lua_range)
    lo, hi = net.lh_range
    return np.concatenate(
        [
            _network_theta(actor.gp),
            _network_theta(actor.th, scale=net.th_range),
            _network_theta(actor.lh, scale=(hi - lo) / 2.0, shift=(hi + lo) / 2.0),
        ]
    )

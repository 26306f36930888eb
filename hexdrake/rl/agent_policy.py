"""Stable-Baselines3's actor-critic policy with hexdrake's networks as the actor (hexdrake.rl.actor).

`HexdrakeActorCritic` is SB3's `ActorCriticPolicy` whose latent policy vector *is* the mean action: the
extractor's actor outputs the action directly and SB3's final linear `action_net` is the identity, so the
Gaussian's mean is exactly `Actor(obs)` and the trained weights export as a parameter vector. The critic is a
tanh MLP over the same observation. Initialisation follows SB3's (orthogonal, gain sqrt(2) on hidden layers)
with the actor's output layers at gain 0.01, as SB3 initialises its `action_net`: the first actions are near
zero, i.e. near the nominal pose (LUA) or the neutral structured action (LSA).
"""

from __future__ import annotations

from typing import Any

import torch
from stable_baselines3.common.policies import ActorCriticPolicy
from torch import nn

from hexdrake.control.networks import NetworkConfig
from hexdrake.rl.actor import Actor


class ActorCriticExtractor(nn.Module):
    """SB3's `mlp_extractor` interface: (actor's mean action, critic's latent) from the observation."""

    def __init__(self, actor: Actor, observation_size: int, critic_hidden: list[int]):
        super().__init__()
        self.actor = actor
        layers: list[nn.Module] = []
        width = observation_size
        for hidden in critic_hidden:
            layers += [nn.Linear(width, hidden), nn.Tanh()]
            width = hidden
        self.critic = nn.Sequential(*layers)
        self.latent_dim_pi = actor.action_size
        self.latent_dim_vf = width

    def forward(self, features: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return self.forward_actor(features), self.forward_critic(features)

    def forward_actor(self, features: torch.Tensor) -> torch.Tensor:
        return self.actor(features)

    def forward_critic(self, features: torch.Tensor) -> torch.Tensor:
        return self.critic(features)


class HexdrakeActorCritic(ActorCriticPolicy):
    """policy_kwargs: kind ("lua" or "lsa"), network (NetworkConfig), critic_hidden (widths), plus SB3's."""

    def __init__(self, *args: Any, kind: str, network: NetworkConfig, critic_hidden: list[int], **kwargs: Any):
        self._kind = kind
        self._network = network
        self._critic_hidden = list(critic_hidden)
        super().__init__(*args, **kwargs)

    @property
    def actor(self) -> Actor:
        extractor = self.mlp_extractor
        assert isinstance(extractor, ActorCriticExtractor)
        return extractor.actor

    def _build_mlp_extractor(self) -> None:
        actor = Actor(self._kind, self._network)
        if actor.observation_size != self.features_dim:
            raise ValueError(
                f"observation: the {self._kind} actor reads {actor.observation_size} values, the "
                f"environment gives {self.features_dim}"
            )
        self.mlp_extractor = ActorCriticExtractor(actor, self.features_dim, self._critic_hidden)

    def _build(self, lr_schedule: Any) -> None:
        super()._build(lr_schedule)
        self.action_net = nn.Identity()
        for layer in self.actor.output_layers():
            nn.init.orthogonal_(layer.weight, gain=0.01)
            nn.init.zeros_(layer.bias)
        # The optimizer SB3 made holds the replaced action_net's weights: make it again over this policy's.
        self.optimizer = self.optimizer_class(self.parameters(), lr=lr_schedule(1), **self.optimizer_kwargs)

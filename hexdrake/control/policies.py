"""The six policies of Chapter 3 and their parameter files.

  sa      structured algorithm: movement generator + tripod controller (Section 2.3.2)
  sa_gp   SA with learned gait phases (GP network)
  sa_th   SA with learned torso height (TH network)
  sa_lh   SA with learned leg lifts (LH network)
  lsa     learnable structured algorithm: GP + TH + LH (Section 2.3.1)
  lua     learnable unstructured algorithm: end-to-end network (Section 2.3.3)

and, beside them, the same networks trained by PPO instead of CMA-ES (hexdrake.rl):

  ppo_lua   LUA's network, trained by PPO
  ppo_lsa   LSA's GP, TH and LH networks, trained by PPO (the GP deciding every leg from one observation)

A policy's parameter vector theta is its networks' weights concatenated in
the order gp, th, lh, lua (those it has). Parameter files: hexdrake.common.files.
"""

from __future__ import annotations

from dataclasses import dataclass

POLICY_NAMES: tuple[str, ...] = ("sa", "sa_gp", "sa_th", "sa_lh", "lsa", "lua")
#: The policies PPO trains; their diagrams are LUA's and LSA's.
PPO_POLICY_NAMES: tuple[str, ...] = ("ppo_lua", "ppo_lsa")
ALL_POLICY_NAMES: tuple[str, ...] = POLICY_NAMES + PPO_POLICY_NAMES


@dataclass(frozen=True)
class PolicySpec:
    name: str
    networks: tuple[str, ...]  # subset of ("gp", "th", "lh", "lua"), in parameter order
    trainer: str = "cma_es"  # what trains it: "cma_es" (hexdrake.learning) or "ppo" (hexdrake.rl)

    @property
    def structured(self) -> bool:
        return "lua" not in self.networks


POLICIES: dict[str, PolicySpec] = {
    "sa": PolicySpec("sa", ()),
    "sa_gp": PolicySpec("sa_gp", ("gp",)),
    "sa_th": PolicySpec("sa_th", ("th",)),
    "sa_lh": PolicySpec("sa_lh", ("lh",)),
    "lsa": PolicySpec("lsa", ("gp", "th", "lh")),
    "lua": PolicySpec("lua", ("lua",)),
    "ppo_lua": PolicySpec("ppo_lua", ("lua",), trainer="ppo"),
    "ppo_lsa": PolicySpec("ppo_lsa", ("gp", "th", "lh"), trainer="ppo"),
}


def policy_spec(name: str) -> PolicySpec:
    if name not in POLICIES:
        raise ValueError(f"policy: unknown policy {name!r}; accepted values are {list(ALL_POLICY_NAMES)}")
    return POLICIES[name]

"""The report's section on PPO: does "structured trains faster, walks smoother, needs no shaping" hold against the
optimizer the field uses for end-to-end policies?

Rendered from the files the campaign's PPO part writes: the held-out evaluation of ppo_lua and ppo_lsa (its
results.csv, beside the CMA-ES grid's), `learning_curves.csv` (hexdrake.experiment.curves), the shipped runs'
PPO logs and the timings. The claims are the thesis's, asked of PPO's two policies; replicates are training
runs (seeds), comparisons Welch's t over them (hexdrake.experiment.statistics), Holm-adjusted over this family.
"""

from __future__ import annotations

import math
from pathlib import Path

from hexdrake.experiment.curves import mean_curve
from hexdrake.experiment.ppo_runs import PPO_LOG_SUFFIX, shipped_ppo_config
from hexdrake.experiment.statistics import Comparison, compare, holm

PPO_SOURCE = ("Stable-Baselines3's PPO defaults, which are the PPO paper's continuous-control settings (Schulman "
              "et al. 2017, Table 3)")


def _value(summary: dict, policy: str, terrain: str, metric: str) -> str:
    cell = summary.get((policy, terrain, 1.0))
    if cell is None:
        return "n/a"
    s = cell["summary"][metric]
    scale = 1000.0 if metric == "D" else 1.0
    if s.n == 0:
        return "n/a"
    if s.n == 1 or not math.isfinite(s.low):
        return f"{s.mean * scale:.4g} (1 run)" if math.isfinite(s.mean) else "n/a"
    return f"{s.mean * scale:.4g} [{s.low * scale:.4g}, {s.high * scale:.4g}] ({s.n} runs)"


def _verdict(c: Comparison, p_holm: float, larger_is_claimed: bool) -> str:
    if not math.isfinite(c.low) or not math.isfinite(p_holm):
        return "inconclusive (no test)"
    if p_holm >= 0.05:
        return "inconclusive"
    return "holds" if (c.mean > 0) == larger_is_claimed else "reversed"


def _reward_at(curves: list[dict], policy: str, terrain: str, seconds: float) -> list[float]:
    """Each run's training reward at its last point at or before `seconds` of experience."""
    values = []
    for seed in sorted({r["search_seed"] for r in curves if r["policy"] == policy and r["terrain"] == terrain}):
        points = [r for r in curves if (r["policy"], r["terrain"], r["search_seed"]) == (policy, terrain, seed)
                  and r["simulated_seconds"] <= seconds and math.isfinite(r["exploring"])]
        if points:
            values.append(max(points, key=lambda r: r["simulated_seconds"])["exploring"])
    return values


def ppo_claims(summary: dict, curves: list[dict], terrains: list[str]) -> list[dict]:
    """The claims asked of PPO's policies on each terrain, with their comparisons and Holm-adjusted verdicts."""
    claims = []
    for terrain in terrains:
        lsa, lua = summary.get(("ppo_lsa", terrain, 1.0)), summary.get(("ppo_lua", terrain, 1.0))
        if lsa is None or lua is None:
            continue
        claims.append({"claim": "PPO-structured walks further than PPO-end-to-end (D)", "terrain": terrain,
                       "comparison": compare(lsa["replicates"]["D"], lua["replicates"]["D"]), "larger": True,
                       "scale": 1000.0})
        claims.append({"claim": "PPO-structured walks smoother (S_d closer to 0)", "terrain": terrain,
                       "comparison": compare(lsa["replicates"]["S_d"], lua["replicates"]["S_d"]), "larger": True,
                       "scale": 1.0})
        gains = _gains(curves, "ppo_lsa", terrain)
        if gains:
            claims.append({"claim": "PPO-structured learns from the sparse reward D (training reward, last update "
                                    "minus first)", "terrain": terrain, "comparison": compare(gains, [0.0]),
                           "larger": True, "scale": 1000.0})
        cma_lsa = [r["simulated_seconds"] for r in curves if r["policy"] == "lsa" and r["terrain"] == terrain]
        if cma_lsa:
            budget = max(cma_lsa)
            claims.append({"claim": f"PPO-structured's training reward is higher after {budget:g} simulated s "
                                    "(CMA-ES's LSA budget): it trains faster; by construction where it leads from "
                                    "the start (the movement generator walks from the first episode)",
                           "terrain": terrain, "by_construction": True,
                           "comparison": compare(_reward_at(curves, "ppo_lsa", terrain, budget),
                                                 _reward_at(curves, "ppo_lua", terrain, budget)),
                           "larger": True, "scale": 1000.0})
    counted = [c for c in claims if not c.get("by_construction")]
    for claim, p in zip(counted, holm([c["comparison"].p_value for c in counted])):
        claim["p_holm"] = p
        claim["verdict"] = _verdict(claim["comparison"], p, claim["larger"])
    for claim in claims:
        if claim.get("by_construction"):
            claim["p_holm"], claim["verdict"] = math.nan, "by construction (not counted)"
    return claims


def _gains(curves: list[dict], policy: str, terrain: str) -> list[float]:
    """Each run's training reward at its last update minus at its first."""
    gains = []
    for seed in sorted({r["search_seed"] for r in curves if r["policy"] == policy and r["terrain"] == terrain}):
        points = sorted((r["simulated_seconds"], r["exploring"]) for r in curves
                        if (r["policy"], r["terrain"], r["search_seed"]) == (policy, terrain, seed)
                        and math.isfinite(r["exploring"]))
        if len(points) >= 2:
            gains.append(points[-1][1] - points[0][1])
    return gains


def _hyperparameters(policies_dir: Path) -> str:
    """PPO's settings as the shipped runs were trained with (the first run's; a note where the runs differ)."""
    configs = [shipped_ppo_config(p) for p in sorted(policies_dir.glob("ppo_*.npz"))]
    if not configs:
        return "no shipped PPO run"
    c = configs[0]
    keys = ("n_envs", "n_steps", "n_epochs", "batch_size", "learning_rate", "gamma", "gae_lambda", "clip_range",
            "ent_coef", "critic_hidden", "reward_scale")
    differ = sorted({k for other in configs for k in keys if getattr(other, k) != getattr(c, k)})
    text = (f"{c.n_envs} environments x {c.n_steps} steps per update, {c.n_epochs} epochs, minibatch "
            f"{c.batch_size}, Adam step {c.learning_rate:g}, discount {c.gamma:g}, GAE {c.gae_lambda:g}, clipping "
            f"{c.clip_range:g}, entropy weight {c.ent_coef:g}; the critic a tanh MLP of {c.critic_hidden}; reward "
            f"x {c.reward_scale:g}")
    return text + (f" (the runs differ in {', '.join(differ)})" if differ else "")


def ppo_markdown(summary: dict, curves: list[dict], terrains: list[str], policies_dir: Path,
                 timings: dict[str, float], figure: str | None) -> str:
    lines = ["## PPO against CMA-ES", "",
             "The same networks trained by PPO (Stable-Baselines3, `python -m hexdrake.rl`) instead of CMA-ES: "
             "`ppo_lua` is LUA's network, `ppo_lsa` LSA's GP, TH and LH networks (its GP deciding every leg from one "
             "observation). The environments' reward is the CMA-ES cell's (LUA's shaping for `ppo_lua`, D for "
             "`ppo_lsa`), the shipped policy the actor's mean action, each run's experience in the table of runs "
             "below (the campaign's default: the simulated seconds of CMA-ES's LUA training on the terrain). "
             "Hyperparameters: " + PPO_SOURCE + ": " + _hyperparameters(policies_dir) + "; the actor is the "
             "policy's own networks; no observation normalisation (the networks' observations are normalised by "
             "design).", ""]
    lines += ["| terrain | policy | held-out D x 1000 | S_d | P_d | falls |", "| --- | --- | --- | --- | --- | --- |"]
    for terrain in terrains:
        for policy in ("lsa", "ppo_lsa", "lua", "ppo_lua"):
            if (policy, terrain, 1.0) in summary:
                lines.append(f"| {terrain} | {policy} | " + " | ".join(_value(summary, policy, terrain, m)
                                                                        for m in ("D", "S_d", "P_d", "falls")) + " |")
    lines += ["", "Wall time and experience of each PPO training (2 cores):", "",
              "| run | simulated s | updates | wall time |", "| --- | --- | --- | --- |"]
    for log in sorted(policies_dir.glob(f"*{PPO_LOG_SUFFIX}")):
        name = log.name[: -len(PPO_LOG_SUFFIX)]
        rows = log.read_text().strip().splitlines()[1:]
        if not rows:
            continue
        last = rows[-1].split(",")
        wall = timings.get(name, float(last[3]))
        lines.append(f"| {name} | {float(last[2]):g} | {len(rows)} | {wall / 60:.1f} min |")
    lines += ["", "The thesis's claims asked of PPO's two policies (Welch's t over training runs, one-sample t for a "
              "gain; Holm-adjusted over the counted rows):", "",
              "| terrain | claim | difference [95 % interval] | ratio | Holm p | verdict |",
              "| --- | --- | --- | --- | --- | --- |"]
    for c in ppo_claims(summary, curves, terrains):
        cmp: Comparison = c["comparison"]
        s = c["scale"]
        interval = (f"{cmp.mean * s:+.3g} [{cmp.low * s:+.3g}, {cmp.high * s:+.3g}]" if math.isfinite(cmp.low)
                    else f"{cmp.mean * s:+.3g}" if math.isfinite(cmp.mean) else "n/a")
        # A ratio of means of opposite signs says nothing.
        ratio = f"{cmp.ratio:.2f}" if math.isfinite(cmp.ratio) and cmp.ratio > 0 else "n/a"
        p = f"{c['p_holm']:.3g}" if math.isfinite(c["p_holm"]) else "n/a"
        lines.append(f"| {c['terrain']} | {c['claim']} | {interval} | {ratio} | {p} | {c['verdict']} |")
    lines += [""]
    for terrain in terrains:
        parts = []
        for policy in ("lsa", "ppo_lsa", "lua", "ppo_lua"):
            x, mean, _, _, n = mean_curve(curves, policy, terrain)
            if x.size:
                parts.append(f"{policy} {mean[-1] * 1000:.3g} after {x[-1]:g} s ({n} run{'s' if n > 1 else ''})")
        if parts:
            lines.append(f"- {terrain}, final training reward x 1000: " + "; ".join(parts) + ".")
    if figure:
        lines += ["", f"![learning curves]({figure})"]
    return "\n".join(lines) + "\n"

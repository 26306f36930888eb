"""The report's section on PPO: does "structured trains faster, walks smoother, needs no shaping" hold against the
optimizer the field uses for end-to-end policies?

Rendered from the files the campaign's PPO part writes: the held-out evaluation of ppo_lua and ppo_lsa (its
results.csv, beside the CMA-ES grid's), `learning_curves.csv` (hexdrake.report.curves), the shipped runs'
PPO logs and the timings. The claims are the thesis's, asked of PPO's two policies; replicates are training
runs (seeds), comparisons Welch's t over them (hexdrake.report.statistics), Holm-adjusted over this family.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from hexdrake.common.files import load_parameters
from hexdrake.experiment.ppo_runs import PPO_LOG_SUFFIX, shipped_ppo_config, training_seconds
from hexdrake.learning.config import trained_config
from hexdrake.report.curves import mean_curve
from hexdrake.report.statistics import Comparison, compare, holm
from hexdrake.report.verdicts import ALPHA, CONTRADICTED, OPPOSITE, REPRODUCED, UNDECIDED, UNTESTABLE
from hexdrake.scoring.evaluator import planned_samples
from hexdrake.simulation.diagram import WalkConfig

#: Where the thesis's end-to-end LUA walks the furthest (Tables 3.2, 3.3); elsewhere the structured ones do.
END_TO_END_FURTHEST = ("flat", "bumps")

PPO_SOURCE = (
    "Stable-Baselines3's PPO defaults, which are the PPO paper's continuous-control settings (Schulman "
    "et al. 2017, Table 3)"
)


#: What a cell's mean can be (Eqs. 2.26-2.28: S_d is minus a sum of squares over a distance walked forward, P_d
#: a power sum over it; falls a share of the episodes): the runs' t interval is cut there.
METRIC_RANGE: dict[str, tuple[float, float]] = {
    "D": (-math.inf, math.inf),
    "S_d": (-math.inf, 0.0),
    "P_d": (0.0, math.inf),
    "falls": (0.0, 1.0),
}


#: Where a difference of two such means can lie (two shares of the episodes differ by at most 1).
DIFFERENCE_RANGE: dict[str, tuple[float, float]] = {"falls": (-1.0, 1.0)}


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
    bottom, top = METRIC_RANGE[metric]
    low, high = max(s.low, bottom), min(s.high, top)
    return f"{s.mean * scale:.4g} [{low * scale:.4g}, {high * scale:.4g}] ({s.n} runs)"


def _without_spread(c: Comparison) -> bool:
    """Every run of each side gave the same value, the two sides different: nothing for a t-test to weigh, so
    nothing counted either way."""
    return c.test.endswith("no spread") and math.isfinite(c.mean) and c.mean != 0.0


def _verdict(c: Comparison, p_holm: float, larger_is_claimed: bool) -> str:
    """The verdict kinds of hexdrake.report.verdicts, at its ALPHA."""
    claimed_side = math.isfinite(c.mean) and c.mean != 0.0 and (c.mean > 0) == larger_is_claimed
    if _without_spread(c):
        return f"{UNTESTABLE} (identical in every run, {'as claimed' if claimed_side else 'against the claim'})"
    if not math.isfinite(c.low) or not math.isfinite(p_holm):
        return f"{UNTESTABLE} (no test)"
    if p_holm >= ALPHA:
        return UNDECIDED if claimed_side else OPPOSITE
    return REPRODUCED if claimed_side else CONTRADICTED


def _shipped_at(curves: list[dict], policy: str, terrain: str, seconds: float) -> list[float]:
    """Each run's shipped measure (PPO: D of the actor's mean action on the training terrains) at its last point at
    or before `seconds` of experience."""
    values = []
    for seed in sorted({r["search_seed"] for r in curves if r["policy"] == policy and r["terrain"] == terrain}):
        points = [
            r
            for r in curves
            if (r["policy"], r["terrain"], r["search_seed"]) == (policy, terrain, seed)
            and r["simulated_seconds"] <= seconds
            and math.isfinite(r["shipped"])
        ]
        if points:
            values.append(max(points, key=lambda r: r["simulated_seconds"])["shipped"])
    return values


def crossover_seconds(curves: list[dict], terrain: str) -> float:
    """The first simulated seconds at which PPO-end-to-end's shipped D, mean over its runs, exceeds
    PPO-structured's (NaN where it never does), both at the points every run of the cell has."""
    x_lua, lua, _, _, _ = mean_curve(curves, "ppo_lua", terrain, "shipped")
    x_lsa, lsa, _, _, _ = mean_curve(curves, "ppo_lsa", terrain, "shipped")
    structured = dict(zip(x_lsa.tolist(), lsa.tolist()))
    for x, value in zip(x_lua.tolist(), lua.tolist()):
        if x in structured and value > structured[x]:
            return float(x)
    return math.nan


def ppo_claims(summary: dict, curves: list[dict], terrains: list[str]) -> list[dict]:
    """The claims asked of PPO's policies on each terrain, with their comparisons and Holm-adjusted verdicts."""
    claims = []
    for terrain in terrains:
        lsa, lua = summary.get(("ppo_lsa", terrain, 1.0)), summary.get(("ppo_lua", terrain, 1.0))
        if lsa is None or lua is None:
            continue
        if terrain in END_TO_END_FURTHEST:
            claims.append(
                {
                    "claim": "PPO-end-to-end walks further than PPO-structured (D; the thesis's LUA reaches "
                    "the furthest on flat and bumps)",
                    "terrain": terrain,
                    "comparison": compare(lua["replicates"]["D"], lsa["replicates"]["D"]),
                    "larger": True,
                    "scale": 1000.0,
                }
            )
        else:
            claims.append(
                {
                    "claim": "PPO-structured walks further than PPO-end-to-end (D; the thesis's LUA falls "
                    "behind the structured policies off the smooth terrains)",
                    "terrain": terrain,
                    "comparison": compare(lsa["replicates"]["D"], lua["replicates"]["D"]),
                    "larger": True,
                    "scale": 1000.0,
                }
            )
        claims.append(
            {
                "claim": "PPO-structured walks smoother (S_d closer to 0)",
                "terrain": terrain,
                "comparison": compare(lsa["replicates"]["S_d"], lua["replicates"]["S_d"]),
                "larger": True,
                "scale": 1.0,
            }
        )
        claims.append(
            {
                "claim": "PPO-end-to-end falls more often than PPO-structured (fraction of the held-out "
                "episodes that tipped over)",
                "terrain": terrain,
                "comparison": compare(lua["replicates"]["falls"], lsa["replicates"]["falls"]),
                "larger": True,
                "scale": 1.0,
                "metric": "falls",
            }
        )
        gains = _gains(curves, "ppo_lsa", terrain)
        if gains:
            claims.append(
                {
                    "claim": "PPO-structured learns from the sparse reward D (training reward, last update "
                    "minus first)",
                    "terrain": terrain,
                    "comparison": compare(gains, [0.0]),
                    "larger": True,
                    "scale": 1000.0,
                }
            )
        cma_lsa = [r["simulated_seconds"] for r in curves if r["policy"] == "lsa" and r["terrain"] == terrain]
        if cma_lsa:
            budget = max(cma_lsa)
            claims.append(
                {
                    "claim": f"PPO-structured's D (the actor's mean action, training terrains) is higher "
                    f"after {budget:g} simulated s (CMA-ES's LSA budget): it trains faster; by "
                    "construction where it leads (the movement generator walks from the first "
                    "episode)",
                    "terrain": terrain,
                    "by_construction": True,
                    "comparison": compare(
                        _shipped_at(curves, "ppo_lsa", terrain, budget), _shipped_at(curves, "ppo_lua", terrain, budget)
                    ),
                    "larger": True,
                    "scale": 1000.0,
                }
            )
    counted = [c for c in claims if not c.get("by_construction")]
    for claim, p in zip(counted, holm([c["comparison"].p_value for c in counted])):
        claim["p_holm"] = p
        claim["verdict"] = _verdict(claim["comparison"], p, claim["larger"])
    for claim in claims:
        if claim.get("by_construction"):
            # Leading is what the method gives; being overtaken by then is not, and is said so.
            led = claim["comparison"].mean > 0
            claim["p_holm"] = math.nan
            claim["verdict"] = (
                "by construction (not counted)"
                if led or not math.isfinite(claim["comparison"].mean)
                else "overtaken (not counted)"
            )
    return claims


def optimizer_claims(summary: dict, terrains: list[str]) -> list[dict]:
    """The same network trained by PPO and by CMA-ES: held-out D and falls, Holm-adjusted over this family."""
    rows = []
    for terrain in terrains:
        for ppo, cma in (("ppo_lsa", "lsa"), ("ppo_lua", "lua")):
            a, b = summary.get((ppo, terrain, 1.0)), summary.get((cma, terrain, 1.0))
            if a is None or b is None:
                continue
            for metric, scale in (("D", 1000.0), ("falls", 1.0)):
                rows.append(
                    {
                        "terrain": terrain,
                        "network": cma,
                        "metric": metric,
                        "scale": scale,
                        "comparison": compare(a["replicates"][metric], b["replicates"][metric]),
                    }
                )
    for row, p in zip(rows, holm([r["comparison"].p_value for r in rows])):
        row["p_holm"] = p
        cmp = row["comparison"]
        if _without_spread(cmp):
            row["verdict"] = f"{UNTESTABLE} ({'PPO' if cmp.mean > 0 else 'CMA-ES'} higher in every run)"
        else:
            row["verdict"] = (
                f"{UNTESTABLE} (no test)"
                if not math.isfinite(p)
                else "undecided"
                if p >= ALPHA
                else "PPO higher"
                if cmp.mean > 0
                else "CMA-ES higher"
            )
    return rows


def _gains(curves: list[dict], policy: str, terrain: str) -> list[float]:
    """Each run's training reward at its last update minus at its first."""
    gains = []
    for seed in sorted({r["search_seed"] for r in curves if r["policy"] == policy and r["terrain"] == terrain}):
        points = sorted(
            (r["simulated_seconds"], r["exploring"])
            for r in curves
            if (r["policy"], r["terrain"], r["search_seed"]) == (policy, terrain, seed)
            and math.isfinite(r["exploring"])
        )
        if len(points) >= 2:
            gains.append(points[-1][1] - points[0][1])
    return gains


def _hyperparameters(policies_dir: Path) -> str:
    """PPO's settings as the shipped runs were trained with (the first run's; a note where the runs differ)."""
    configs = [shipped_ppo_config(p) for p in sorted(policies_dir.glob("ppo_*.npz"))]
    if not configs:
        return "no shipped PPO run"
    c = configs[0]
    keys = (
        "n_envs",
        "n_steps",
        "n_epochs",
        "batch_size",
        "learning_rate",
        "gamma",
        "gae_lambda",
        "clip_range",
        "ent_coef",
        "critic_hidden",
        "reward_scale",
    )
    differ = sorted({k for other in configs for k in keys if getattr(other, k) != getattr(c, k)})
    text = (
        f"{c.n_envs} environments x {c.n_steps} steps per update, {c.n_epochs} epochs, minibatch "
        f"{c.batch_size}, Adam step {c.learning_rate:g}, discount {c.gamma:g}, GAE {c.gae_lambda:g}, clipping "
        f"{c.clip_range:g}, entropy weight {c.ent_coef:g}; the critic a tanh MLP of {c.critic_hidden}; reward "
        f"x {c.reward_scale:g}"
    )
    return text + (f" (the runs differ in {', '.join(differ)})" if differ else "")


def fall_times(rows: list[dict], policy: str, terrain: str) -> list[float]:
    """s into the episode at which each of `policy`'s held-out episodes on `terrain` that tipped over ended (its
    evaluator samples over the planned ones, times the episode's seconds)."""
    period = WalkConfig().generator.period
    return [
        float(r["seconds"]) * float(r["samples"]) / planned_samples(float(r["seconds"]), period)
        for r in rows
        if (r["group"], r["policy"], r["terrain"]) == ("grid", policy, terrain) and r["fell"] and not r["error"]
    ]


def _training_episode_seconds(policies_dir: Path, policy: str, terrain: str) -> float:
    """The episode length `policy`'s shipped PPO runs on `terrain` trained with (NaN without one)."""
    for path in sorted(policies_dir.glob(f"{policy}_{terrain}_s*.npz")):
        return float(shipped_ppo_config(path).walk.seconds)
    return math.nan


def _experience(policies_dir: Path, policy: str, terrain: str) -> str:
    """The simulated seconds each shipped run of `policy` on `terrain` trained on: a CMA-ES run's G x J candidates
    x episodes x episode length plus its selection's re-scoring, a PPO run's last logged step."""
    seconds = set()
    for path in sorted(policies_dir.glob(f"{policy}_{terrain}_s*.npz")):
        if policy.startswith("ppo_"):
            log = path.with_name(path.name[: -len(".npz")] + PPO_LOG_SUFFIX)
            rows = log.read_text().strip().splitlines()[1:] if log.is_file() else []
            if rows:
                seconds.add(float(rows[-1].split(",")[2]))
            continue
        config = trained_config(path, load_parameters(path, policy=policy)["config"])
        selection = config.selection
        rescoring = selection.candidates * len(selection.terrain_seeds) * selection.evals * config.walk.seconds
        seconds.add(training_seconds(config) + rescoring)
    return ", ".join(f"{s:g}" for s in sorted(seconds)) or "n/a"


def ppo_markdown(
    summary: dict,
    curves: list[dict],
    terrains: list[str],
    policies_dir: Path,
    timings: dict[str, float],
    figure: str | None,
    episodes: list[dict] | None = None,
) -> str:
    lines = [
        "## PPO against CMA-ES",
        "",
        "The same networks trained by PPO (Stable-Baselines3, `python -m hexdrake.rl`) instead of CMA-ES: "
        "`ppo_lua` is LUA's network, `ppo_lsa` LSA's GP, TH and LH networks (its GP deciding every leg from one "
        "observation). The environments' reward is the CMA-ES cell's (LUA's shaping for `ppo_lua`, D for "
        "`ppo_lsa`), the shipped policy the actor's mean action, each run's experience in the table of runs "
        "below (the campaign's default: the simulated seconds of CMA-ES's LUA training on the terrain). "
        "Hyperparameters: " + PPO_SOURCE + ": " + _hyperparameters(policies_dir) + "; the actor is the "
        "policy's own networks; no observation normalisation (the networks' observations are normalised by "
        "design).",
        "",
    ]
    lines += [
        "| terrain | policy | training experience, simulated s per run | held-out D x 1000 | S_d | P_d | falls |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for terrain in terrains:
        for policy in ("lsa", "ppo_lsa", "lua", "ppo_lua"):
            if (policy, terrain, 1.0) in summary:
                lines.append(
                    f"| {terrain} | {policy} | {_experience(policies_dir, policy, terrain)} | "
                    + " | ".join(_value(summary, policy, terrain, m) for m in ("D", "S_d", "P_d", "falls"))
                    + " |"
                )
    lines += [
        "",
        "Each value is the mean over the training runs with its 95 % t interval, cut at what the metric can be "
        "(S_d at most 0, P_d at least 0, falls, a share of the episodes, within 0 and 1; below, a difference of "
        "two such shares within -1 and 1).",
        "",
        "Wall time and experience of each PPO training:",
        "",
        "| run | simulated s | updates | wall time |",
        "| --- | --- | --- | --- |",
    ]
    for log in sorted(policies_dir.glob(f"*{PPO_LOG_SUFFIX}")):
        name = log.name[: -len(PPO_LOG_SUFFIX)]
        rows = log.read_text().strip().splitlines()[1:]
        if not rows:
            continue
        last = rows[-1].split(",")
        wall = timings.get(name, float(last[3]))
        lines.append(f"| {name} | {float(last[2]):g} | {len(rows)} | {wall / 60:.1f} min |")
    lines += [
        "",
        "The thesis's claims asked of PPO's two policies (Welch's t over training runs, one-sample t for a "
        "gain; Holm-adjusted over the counted rows):",
        "",
        "| terrain | claim | difference [95 % interval] | ratio | Holm p | verdict |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    claims = ppo_claims(summary, curves, terrains)
    for c in claims:
        lines.append(f"| {c['terrain']} | {c['claim']} | " + _difference(c) + f" | {c['verdict']} |")
    optimizers = optimizer_claims(summary, terrains)
    if optimizers:
        lines += [
            "",
            "The same network trained by PPO and by CMA-ES (held-out; difference PPO minus CMA-ES; Welch's t "
            "over training runs, Holm-adjusted over this table):",
            "",
            "| terrain | network | metric | difference [95 % interval] | ratio | Holm p | verdict |",
            "| --- | --- | --- | --- | --- | --- | --- |",
        ]
        for r in optimizers:
            lines.append(
                f"| {r['terrain']} | {r['network']} | {r['metric']} | " + _difference(r) + f" | {r['verdict']} |"
            )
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
    answer = _answer(summary, curves, terrains, claims, episodes or [], policies_dir)
    if answer:
        lines += ["", answer]
    return "\n".join(lines) + "\n"


def _difference(row: dict) -> str:
    """The difference [interval] | ratio | Holm p cells of a comparison row."""
    cmp: Comparison = row["comparison"]
    s = row["scale"]
    bottom, top = DIFFERENCE_RANGE.get(row.get("metric", ""), (-math.inf, math.inf))
    interval = (
        f"{cmp.mean * s:+.3g} [{max(cmp.low, bottom) * s:+.3g}, {min(cmp.high, top) * s:+.3g}]"
        if math.isfinite(cmp.low)
        else f"{cmp.mean * s:+.3g}"
        if math.isfinite(cmp.mean)
        else "n/a"
    )
    # A ratio of means of opposite signs says nothing.
    ratio = f"{cmp.ratio:.2f}" if math.isfinite(cmp.ratio) and cmp.ratio > 0 else "n/a"
    p = f"{row['p_holm']:.3g}" if math.isfinite(row["p_holm"]) else "n/a"
    return f"{interval} | {ratio} | {p}"


def _mean(summary: dict, policy: str, terrain: str, metric: str) -> float:
    cell = summary.get((policy, terrain, 1.0))
    return cell["summary"][metric].mean if cell is not None else math.nan


def _said(verdicts: dict[str, str], prefix: str) -> str:
    """The verdict of the claim whose text starts with `prefix`."""
    return next((v for k, v in verdicts.items() if k.startswith(prefix)), "not asked")


def _answer(
    summary: dict, curves: list[dict], terrains: list[str], claims: list[dict], episodes: list[dict], policies_dir: Path
) -> str:
    """The paragraph that reads the section: the thesis's three claims, terrain by terrain, numbers from the above."""
    sentences = []
    for terrain in terrains:
        if ("ppo_lsa", terrain, 1.0) not in summary or ("ppo_lua", terrain, 1.0) not in summary:
            continue
        verdicts = {c["claim"]: c["verdict"] for c in claims if c["terrain"] == terrain}

        D_lsa, D_lua = _mean(summary, "ppo_lsa", terrain, "D"), _mean(summary, "ppo_lua", terrain, "D")
        S_lsa, S_lua = _mean(summary, "ppo_lsa", terrain, "S_d"), _mean(summary, "ppo_lua", terrain, "S_d")
        f_lsa, f_lua = _mean(summary, "ppo_lsa", terrain, "falls"), _mean(summary, "ppo_lua", terrain, "falls")
        crossover = crossover_seconds(curves, terrain)
        overtaken = (
            f"PPO-end-to-end's D passes PPO-structured's after {crossover:g} simulated s"
            if math.isfinite(crossover)
            else "PPO-end-to-end's D never passes PPO-structured's"
        )
        further = (
            _said(verdicts, "PPO-end-to-end walks further")
            if terrain in END_TO_END_FURTHEST
            else _said(verdicts, "PPO-structured walks further")
        )
        thesis = (
            "the thesis's LUA walks the furthest there"
            if terrain in END_TO_END_FURTHEST
            else "the thesis's structured policies walk further there"
        )
        smoother = _said(verdicts, "PPO-structured walks smoother")
        falls = _said(verdicts, "PPO-end-to-end falls more often")
        learns = _said(verdicts, "PPO-structured learns from the sparse reward")
        times = fall_times(episodes, "ppo_lua", terrain)
        when = (
            f" (at {np.median(times):.2g} s of the episode, median; its training episodes lasted "
            f"{_training_episode_seconds(policies_dir, 'ppo_lua', terrain):g} s)"
            if times
            else ""
        )
        sentences.append(
            f"On {terrain}, PPO-end-to-end walks {D_lua / D_lsa:.2g}x PPO-structured's held-out D ({thesis}: "
            f"{further}) and falls in "
            f"{100 * f_lua:.0f} % of its held-out episodes{when} against {100 * f_lsa:.0f} %; its S_d is "
            f"{S_lua / S_lsa:.2g}x PPO-structured's (smoother: {smoother}; falls: {falls}). Faster training: "
            f"{overtaken} (the structured policy's lead before that is the method's). No shaping: PPO-structured "
            f"learns from D alone ({learns}); PPO-end-to-end was trained with LUA's shaped reward, as CMA-ES's LUA, "
            "so whether PPO needs the shaping is not measured here."
        )
    if not sentences:
        return ""
    counted = [c for c in claims if not c.get("by_construction")]
    tally = {v: sum(1 for c in counted if c["verdict"] == v) for v in dict.fromkeys(c["verdict"] for c in counted)}
    return (
        '**Does "structured trains faster, walks smoother, needs no shaping" hold against PPO?** '
        + " ".join(sentences)
        + " Of the "
        + str(len(counted))
        + " counted rows: "
        + ", ".join(f"{n} {v}" for v, n in tally.items())
        + "."
    )

"""Tables and figures of the paper's evaluation from the runs in ``eval/results/runs`` (``make report``).

Every run directory written by :mod:`larl.evaluate` is read (its ``config.json`` names the
simulator, decider, planner variant and the checkpoint's training reward); for each simulator:

- ``table2_<sim>``: Table II layout, method × scenario: TTC S., S.R. [95 % CI] over all tracks
  and over the tracks the spawn oracle calls survivable (:mod:`larl.oracle`), Avg./Max. Pro.,
  Avg. Vel, Avg. Jerk, Avg. Acc. (each over all tracks / over the successful ones), Avg. L.C. as
  "round (mean)";
- ``table3_ablation_<sim>``: LA-RL and its ablations (less slack, simple reward) on the
  challenging scenarios;
- ``table4_lane_change_<sim>``: lane-change intention in low density (left, right, max);
- ``table5_control_efficiency_<sim>``: average driving time and seconds per decision on the
  challenging scenarios, with the paper's DiLu and ADRD rows quoted (not reproduced);
- ``fig_success_rate_<sim>.png``: success rate per method and scenario with 95 % CIs, and (in
  highway-env's, where the paper measured them) its quoted LA-RL / DiLu / GRAD / Hybrid-Driving
  numbers (hatched, "quoted");
- ``fig_success_steps_<sim>.png``: success steps per method and scenario (box plot);
- ``paper_comparison``: every method and setting of the paper's Tables II-III (:mod:`larl.paper`, quoted)
  beside larl's rows of the same method in each simulator (S.R. with CI, jerk, lane changes);
- ``cross_sim``: success rate per scenario and method in highway-env and SUMO, the difference,
  and each rate's 95 % CI, over the tracks run in both (paired: the same seeds, the same initial
  traffic);
- ``taxonomy_<sim>``: every failed track's class (:mod:`larl.taxonomy`) per method and scenario;
- ``safety_suite``: the scripted safety cases (:mod:`larl.safety_suite`) per simulator, decider
  and family: cases, those the oracle calls avoidable in lane, collisions in those and in the
  others;
- ``robustness`` (with ``robustness_cross_sim`` and ``fig_robustness.png``): the runs under a
  traffic variant (:mod:`larl.robustness`), S.R. per simulator, method and variant on the
  challenging settings, the paired change against the default traffic (McNemar), and each
  variant's cross-simulator gap;
- ``paired_variants``: under each traffic variant, LA-RL (each training seed) against lane keep and
  the rule decider of the same variant (McNemar, paired progress); every other table holds the
  default traffic only;
- ``before_after``: success rates before the safety layer (metrics version 1, extracted from git
  by :mod:`larl.before_after`) and now, paired over the tracks in both.

Every run must carry the current metrics version (:data:`larl.metrics.METRICS_VERSION`): the
report refuses to mix versions and names the runs to redo or remove.

Markdown, CSV and LaTeX go to ``eval/results/report/``; the README's report block is rewritten.
Success-rate intervals are Wilson score intervals (:func:`larl.stats.wilson_interval`).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from larl.before_after import BEFORE_FILE  # noqa: E402
from larl.config import EARLY_FAILURE, LONG_STAND, REVERSAL_WINDOW, SIMULATORS, PlannerConfig  # noqa: E402
from larl.deciders import REGISTRY, decider_label  # noqa: E402
from larl.evaluate import RUNS, read_run  # noqa: E402
from larl.metrics import METRICS_VERSION, summarise_tracks  # noqa: E402
from larl.paper import OTHER_EFFICIENCY, OTHER_SUCCESS, TABLE_RESULTS  # noqa: E402
from larl.paths import README, ROOT, VARIANTS  # noqa: E402
from larl.protocols import get_protocol  # noqa: E402
from larl.readme import splice  # noqa: E402
from larl.safety_suite import SAFETY_DIR  # noqa: E402
from larl.sims import simulator_info  # noqa: E402
from larl.site import build_site, site_size  # noqa: E402
from larl.stats import mcnemar_exact, paired_difference  # noqa: E402
from larl.tables import markdown_table, metric_cells, round_mean, success_rate_cell  # noqa: E402
from larl.taxonomy import CLASSES  # noqa: E402
from larl.variants import load_variant  # noqa: E402

REPORT = RUNS.parent / "report"
DEFAULT_TRAFFIC = "default"  # the traffic column of runs without a traffic variant
SHORT_LABELS = {"Lane keep + MPC": "keep", "Rule (gap acceptance) + MPC": "rule"}
DENSITY_LABELS = {"lane-3-density-1.0": "Low", "lane-3-density-2.0": "Medium", "lane-3-density-3.0": "High"}
VARIANT_BASELINES = ("keep", "rule")  # what LA-RL is paired with under a traffic variant
SETTING_LABELS = {"lane-4-density-2.0": "L4-D2.0", "lane-5-density-2.5": "L5-D2.5", "lane-5-density-3.0": "L5-D3.0"}


def quoted_success() -> dict[str, dict[str, float]]:
    """The paper's success rates [%] per scenario of LA-RL and of the methods larl does not run (hatched
    bars beside ours in the paper's simulator's figure)."""
    return {"LA-RL (paper)": {s: r.success_rate for s, r in TABLE_RESULTS[("larl", None)].items()}, **OTHER_SUCCESS}


def method_label(config: dict) -> str:
    """A run's method in tables: the decider's registry label, the training reward when it is the
    ablation's, and the planner variant when it is not the decider's own."""
    info = REGISTRY.get(config["decider"])
    label = info.label if info else config["decider"]
    training = config.get("checkpoint_training") or {}
    if config["decider"] == "larl" and training.get("reward") == "simple":  # the baselines train on it anyway
        label += " simple reward"
    if config.get("planner_variant", "slack") != (info.planner if info else "slack"):
        label += f" {config['planner_variant']}"
    return label


def load_tracks(runs: Path = RUNS, shortened: bool = False) -> pd.DataFrame:
    """One row per finished track of every run: sim, method, scenario, index, its run directory's name
    (``run``), and its metrics.

    Runs with a ``--duration`` override are not the paper's protocol and are skipped unless
    ``shortened``."""
    rows, source = [], {}
    configs = {path.parent: read_run(path.parent) for path in sorted(Path(runs).glob("*/config.json"))}
    stale = sorted(out.name for out, (config, _) in configs.items()
                   if config.get("metrics_version") != METRICS_VERSION)
    if stale:
        raise ValueError(f"runs of another metrics version than {METRICS_VERSION} (the report never mixes "
                         f"versions): {', '.join(stale)}; re-run them or remove them")
    for out, (config, tracks) in configs.items():
        if config.get("duration") is not None and not shortened:
            continue
        seed = training_seed(config)
        traffic = (config.get("traffic_variant") or {}).get("name", DEFAULT_TRAFFIC)
        for t in tracks:
            key = config["sim"], method_label(config), t["scenario"], t["index"], seed, traffic
            if key in source:  # two configurations of one method (say eager and --compile): never mixed
                raise ValueError(f"track {key[3]} of {key[2]} for {key[1]} in {key[0]} ({traffic} traffic) is in two "
                                 f"runs: {source[key].name} and {out.name}; remove one")
            source[key] = out
            rows.append({"sim": key[0], "method": key[1], "scenario": key[2], "index": key[3], "training_seed": seed,
                         "traffic": traffic, "run": out.name, "decider": config["decider"],
                         "planner": config.get("planner_variant", "slack"),
                         "checkpoint_sha256": config.get("checkpoint_sha256") or "", **t["metrics"]})
    return pd.DataFrame(rows)


def robustness_table(tracks: pd.DataFrame, scenarios: list[str]) -> pd.DataFrame:
    """Per simulator, method and traffic variant, over ``scenarios`` pooled: S.R. with its 95 % CI,
    and the paired change against the default traffic on the same seeds (exact McNemar test)."""
    t = tracks[tracks["scenario"].isin(scenarios)]
    rows = []
    for (sim, method, traffic), g in t[t["traffic"] != DEFAULT_TRAFFIC].groupby(["sim", "method", "traffic"]):
        base = t[(t["sim"] == sim) & (t["method"] == method) & (t["traffic"] == DEFAULT_TRAFFIC)]
        paired = g.merge(base, on=["scenario", "index"], suffixes=("", "_default"))
        r = next(summarise_tracks(g, ["sim"]).itertuples())
        row = {"Simulator": sim, "Method": method, "Traffic variant": traffic, "Tracks": len(g),
               "S.R. [%] [95% CI]": success_rate_cell(r), "S.R. survivable [%]": f"{r.sr_survivable:.1f}"}
        if len(paired):
            only_variant, only_default, p = mcnemar_exact(paired["success"].astype(bool).tolist(),
                                                          paired["success_default"].astype(bool).tolist())
            change = 100 * (paired["success"].astype(bool).mean() - paired["success_default"].astype(bool).mean())
            row.update({"Paired tracks": len(paired),
                        "S.R. default traffic [%]": f"{100 * paired['success_default'].astype(bool).mean():.1f}",
                        "Change [pp]": f"{change:+.1f}", "Only variant / only default succeeded":
                            f"{only_variant} / {only_default}", "McNemar p": f"{p:.3g}"})
        rows.append(row)
    return pd.DataFrame(rows)


def simulator_pairs(g: pd.DataFrame, on: list[str]):
    """(reference simulator, other simulator, their rows of ``g`` merged on ``on``) for each simulator
    beside the paper's (the first of :data:`larl.config.SIMULATORS`) with rows in common; columns
    ``<name>_<sim>`` for each of the two."""
    reference, *others = [s for s in SIMULATORS if s in set(g["sim"])] or [None]
    for other in others:
        paired = g[g["sim"] == reference].merge(g[g["sim"] == other], on=on, suffixes=(f"_{reference}", f"_{other}"))
        if not paired.empty:
            yield reference, other, paired


def _sim_label(sim: str) -> str:
    return simulator_info(sim).label


def robustness_cross_sim(tracks: pd.DataFrame, scenarios: list[str]) -> pd.DataFrame:
    """Per method and traffic (default included): S.R. in each simulator over the tracks run in both,
    and the other simulator's minus the paper's."""
    t = tracks[tracks["scenario"].isin(scenarios)]
    rows = []
    for (method, traffic), g in t.groupby(["method", "traffic"]):
        for ref, other, paired in simulator_pairs(g, ["scenario", "index"]):
            a, b = (100 * paired[f"success_{s}"].astype(bool).mean() for s in (ref, other))
            rows.append({"Method": method, "Traffic variant": traffic, "Paired tracks": len(paired),
                         f"S.R. {_sim_label(ref)} [%]": f"{a:.1f}", f"S.R. {_sim_label(other)} [%]": f"{b:.1f}",
                         f"{_sim_label(other)} − {_sim_label(ref)} [pp]": f"{b - a:+.1f}"})
    return pd.DataFrame(rows)


def expressible(traffic: str, sim: str) -> bool:
    """Whether simulator ``sim`` can run the traffic variant named ``traffic`` (its committed file's
    verdict; True for the default traffic and for a variant without a committed file)."""
    path = VARIANTS / f"{traffic}.toml"
    if traffic == DEFAULT_TRAFFIC or not path.exists():
        return True
    return load_variant(path).unsupported_in(sim) is None


def robustness_figure(tracks: pd.DataFrame, scenarios: list[str], out: Path) -> Path | None:
    """``fig_robustness.png``: one heat map per simulator, methods × traffic (default first), cells
    the S.R. [%] over ``scenarios`` with the change against the default traffic written in, "n/a"
    where the simulator cannot express the variant (an empty cell: not run yet); only the methods
    run under a variant somewhere."""
    t = tracks[tracks["scenario"].isin(scenarios)]
    varied = t[t["traffic"] != DEFAULT_TRAFFIC]
    if varied.empty:
        return None
    t = t[t["method"].isin(set(varied["method"]))]
    sims = list(dict.fromkeys(varied["sim"]))
    variants = [DEFAULT_TRAFFIC, *sorted(set(varied["traffic"]))]
    methods = list(dict.fromkeys(t["method"]))
    fig, axes = plt.subplots(len(sims), 1, figsize=(max(7.0, 1.1 * len(variants) + 3),
                                                    0.6 * len(methods) * len(sims) + 1.5),
                             squeeze=False)
    for ax, sim in zip(axes[:, 0], sims, strict=True):
        rates = t[t["sim"] == sim].groupby(["method", "traffic"])["success"].mean().mul(100)
        grid = np.array([[rates.get((m, v), np.nan) for v in variants] for m in methods])
        runnable = [expressible(v, sim) for v in variants]  # each variant's file read once per simulator
        ax.imshow(grid, cmap="RdYlGn", vmin=0, vmax=100, aspect="auto")
        for i, j in np.ndindex(grid.shape):
            if not np.isnan(grid[i, j]):
                change = "" if j == 0 or np.isnan(grid[i, 0]) else f"\n{grid[i, j] - grid[i, 0]:+.0f}"
                ax.text(j, i, f"{grid[i, j]:.0f}{change}", ha="center", va="center", fontsize=7)
            elif not runnable[j]:
                ax.text(j, i, "n/a", ha="center", va="center", fontsize=7, color="grey")
        ax.set_xticks(range(len(variants)), variants, rotation=35, ha="right", fontsize=7)
        ax.set_yticks(range(len(methods)), methods, fontsize=7)
        ax.set_title(f"{sim}: S.R. [%] on the challenging settings (below: change vs default traffic; "
                     f"n/a: {sim} cannot express the variant)", fontsize=8)
    fig.tight_layout()
    path = out / "fig_robustness.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def table_tracks(tracks: pd.DataFrame) -> pd.DataFrame:
    """The rows the tables and the site show: default traffic, training seed 0 (the shipped checkpoints)."""
    return tracks[(tracks["traffic"] == DEFAULT_TRAFFIC) & (tracks["training_seed"] == 0)]


def training_seed(config: dict) -> int:
    """The training seed of a run's checkpoint (0 for checkpoints that do not record one, and for
    deciders without training)."""
    return int(config.get("checkpoint_seed") or 0)


def seeds_table(tracks: pd.DataFrame) -> pd.DataFrame:
    """Per simulator, method and scenario trained with several seeds: each seed's success rate and
    the mean and standard deviation across them (success rate, progress), each seed's over its tracks,
    and each seed's lane-change behaviour (changes per track, share reversed, lane-keep share: Table IV's)."""
    rows = []
    for (sim, method, scenario), g in tracks.groupby(["sim", "method", "scenario"], sort=False):
        per_seed = g.groupby("training_seed").agg(sr=("success", "mean"), progress=("progress", "mean"),
                                                  tracks=("success", "size"), changes=("lane_changes", "mean"),
                                                  changes_sum=("lane_changes", "sum"),
                                                  reversed_sum=("reversed_changes", "sum"),
                                                  keep=("keep_share", "mean"))
        if len(per_seed) < 2:
            continue
        reversed_share = 100 * per_seed["reversed_sum"] / per_seed["changes_sum"].where(per_seed["changes_sum"] > 0)
        sr, progress = 100 * per_seed["sr"], per_seed["progress"]
        rows.append({"Simulator": sim, "Method": method, "Scenario": scenario,
                     "Training seeds": ", ".join(str(s) for s in per_seed.index),
                     "Tracks per seed": ", ".join(str(n) for n in per_seed["tracks"]),
                     "S.R. per seed [%]": " / ".join(f"{v:.1f}" for v in sr),
                     "S.R. mean ± sd [%]": f"{sr.mean():.1f} ± {sr.std(ddof=1):.1f}",
                     "Progress mean ± sd [m]": f"{progress.mean():.0f} ± {progress.std(ddof=1):.0f}",
                     "L.C. per track per seed": " / ".join(f"{v:.2f}" for v in per_seed["changes"]),
                     f"Reversed ≤ {REVERSAL_WINDOW:g} s per seed [% of L.C.]": " / ".join(
                         "–" if v != v else f"{v:.0f}" for v in reversed_share),
                     "Lane keep per seed [% of decisions]": " / ".join(f"{100 * v:.0f}" for v in per_seed["keep"])})
    return pd.DataFrame(rows)


def aggregate(tracks: pd.DataFrame) -> pd.DataFrame:
    """Per (sim, method, scenario): the Table II quantities and the success-rate CI."""
    return summarise_tracks(tracks, ["sim", "method", "scenario"])


def write_table(name: str, frame: pd.DataFrame, title: str, out: Path) -> list[str]:
    """Write ``frame`` as Markdown, CSV and LaTeX; return the Markdown lines (title first)."""
    out.mkdir(parents=True, exist_ok=True)
    frame.to_csv(out / f"{name}.csv", index=False)
    (out / f"{name}.tex").write_text(frame.to_latex(index=False, escape=True))
    lines = [f"**{title}**", "", *markdown_table(frame)]
    (out / f"{name}.md").write_text("\n".join(lines) + "\n")
    return lines


def metric_rows(agg: pd.DataFrame, scenarios: list[str], labels: dict[str, str], column: str) -> pd.DataFrame:
    rows = []
    for r in agg[agg["scenario"].isin(scenarios)].itertuples():
        rows.append({"Method": r.method, column: labels[r.scenario], **metric_cells(r)})
    frame = pd.DataFrame(rows)
    if frame.empty:
        return frame
    order = {s: i for i, s in enumerate(labels.values())}
    return frame.sort_values(["Method", column], key=lambda c: c.map(order) if c.name == column else c)


def figures(agg: pd.DataFrame, tracks: pd.DataFrame, sim: str, out: Path) -> list[Path]:
    scenarios = [s for p in get_protocol("all") for s in p.scenarios if s in set(agg["scenario"])]
    methods = list(dict.fromkeys(agg["method"]))
    quoted = {m: v for m, v in quoted_success().items() if sim == SIMULATORS[0] and any(s in scenarios for s in v)}
    series = methods + list(quoted)
    fig, ax = plt.subplots(figsize=(max(8, 1.4 * len(scenarios) + 4), 3.8))
    width = 0.8 / max(len(series), 1)
    x = np.arange(len(scenarios))
    for k, name in enumerate(series):
        if name in quoted:
            values = [quoted[name].get(s, np.nan) for s in scenarios]
            ax.bar(x + k * width, values, width, label=f"{name}, quoted", hatch="//", alpha=0.45)
            continue
        rows = agg[agg["method"] == name].set_index("scenario").reindex(scenarios)
        err = np.clip(np.vstack([rows["success_rate"] - rows["sr_low"], rows["sr_high"] - rows["success_rate"]]),
                      0.0, None)  # rounding can leave -1e-14 at 0 % or 100 %
        ax.bar(x + k * width, rows["success_rate"], width, yerr=err, capsize=2, label=name)
    ax.set_xticks(x + 0.4 - width / 2, [s.replace("-density-", " d") for s in scenarios], fontsize=8)
    ax.set_ylabel("success rate [%] (95% CI)")
    ax.set_ylim(0, 105)
    ax.set_title(f"Success rate by method and setting ({sim})", fontsize=10)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    bars = out / f"fig_success_rate_{sim}.png"
    fig.savefig(bars, dpi=120)
    plt.close(fig)

    fig, axes = plt.subplots(1, len(scenarios), figsize=(2.3 * len(scenarios) + 1, 3.4), squeeze=False)
    for ax, scenario in zip(axes[0], scenarios, strict=True):
        data = [tracks[(tracks["method"] == m) & (tracks["scenario"] == scenario)]["success_steps"] for m in methods]
        ax.boxplot(data, tick_labels=[SHORT_LABELS.get(m, m.replace(" ", "\n")) for m in methods])
        ax.set_ylim(0, 1.05 * max((max(d, default=0) for d in data), default=1))
        ax.set_title(scenario.replace("-density-", " d"), fontsize=8)
        ax.tick_params(axis="x", labelsize=7, rotation=30)
    axes[0][0].set_ylabel("success steps")
    fig.suptitle(f"Success steps per track ({sim})", fontsize=10)
    fig.tight_layout()
    boxes = out / f"fig_success_steps_{sim}.png"
    fig.savefig(boxes, dpi=120)
    plt.close(fig)
    return [bars, boxes]


def paper_comparison_table(agg: pd.DataFrame) -> pd.DataFrame:
    """Each method and setting of the paper's Tables II-III (:mod:`larl.paper`) beside ours in each simulator:
    S.R. with its 95 % CI (and whether the paper's lies inside it, in the paper's simulator), jerk over the
    successful tracks, lane changes per track; "–" where larl has no run of it yet."""
    labels = DENSITY_LABELS | SETTING_LABELS
    rows = []
    for (decider, tag), settings in TABLE_RESULTS.items():
        method = REGISTRY[decider].label + (f" {tag}" if tag else "")
        for scenario, paper in settings.items():
            row = {"Method": method, "Setting": labels[scenario], "Paper S.R. [%]": f"{paper.success_rate:.1f}",
                   "Paper jerk [m/s³]": f"{paper.jerk:.2f}", "Paper L.C.": f"{paper.lane_changes:.2f}"}
            for sim in SIMULATORS:
                name = _sim_label(sim)
                r = next(agg[(agg["sim"] == sim) & (agg["method"] == method)
                             & (agg["scenario"] == scenario)].itertuples(), None)
                row[f"{name} S.R. [%] [95% CI]"] = "–" if r is None else success_rate_cell(r)
                if sim == SIMULATORS[0]:
                    row["Paper's S.R. in that CI"] = "–" if r is None else (
                        "yes" if r.sr_low <= paper.success_rate <= r.sr_high else "no")
                row[f"{name} jerk, successful [m/s³]"] = "–" if r is None or np.isnan(r.avg_jerk_success) else \
                    f"{r.avg_jerk_success:.2f}"
                row[f"{name} L.C."] = "–" if r is None else f"{r.avg_lane_changes:.2f}"
            rows.append(row)
    return pd.DataFrame(rows)


def in_protocol_order(groups) -> list:
    """A groupby's (key, frame) items sorted by key, the key's last part (a scenario) in protocol order
    (three-lane first, then challenging): the tables' row order."""
    rank = {s: i for i, s in enumerate(s for p in get_protocol("all") for s in p.scenarios)}
    return sorted(groups, key=lambda item: (*item[0][:-1], rank.get(item[0][-1], len(rank))))


def cross_sim_table(tracks: pd.DataFrame) -> pd.DataFrame:
    """Success rates of each method and scenario in both simulators over the tracks run in both
    (paired: the same seeds, the same initial traffic), so a run holding more tracks in one
    simulator does not compare different seeds."""
    rows = []
    for (method, scenario), g in in_protocol_order(tracks.groupby(["method", "scenario"])):
        for ref, other, paired in simulator_pairs(g[["sim", "index"]], ["index"]):
            common = g[g["index"].isin(paired["index"])]
            by = {r.sim: r for r in summarise_tracks(common, ["sim"]).itertuples()}
            a, b = by[ref], by[other]
            ref_name, other_name = _sim_label(ref), _sim_label(other)
            rows.append({"Scenario": scenario, "Method": method, "Paired tracks": len(paired),
                         f"S.R. {ref_name} [%] [95% CI]": success_rate_cell(a),
                         f"S.R. {other_name} [%] [95% CI]": success_rate_cell(b),
                         f"{other_name} − {ref_name} [pp]": f"{b.success_rate - a.success_rate:+.1f}",
                         f"Avg. Vel {ref_name} / {other_name} [m/s]": f"{a.avg_velocity:.1f} / {b.avg_velocity:.1f}"})
    return pd.DataFrame(rows)


def before_after_table(tracks: pd.DataFrame, before_file: Path = BEFORE_FILE) -> pd.DataFrame:
    """Success rate per simulator, method and scenario before the safety layer and now, over the
    tracks (seeds) present in both, driven by the same checkpoint (digest) where the method has one."""
    if not before_file.is_file():
        return pd.DataFrame()
    before = pd.read_csv(before_file, keep_default_na=False, dtype={"checkpoint_sha256": str})
    if "checkpoint_sha256" not in before:
        raise ValueError(f"{before_file} predates the checkpoint column: regenerate it (python -m larl.before_after "
                         "--ref <the commit of the version-1 runs>)")
    before["method"] = [method_label({"decider": r.decider, "planner_variant": r.planner_variant,
                                      "checkpoint_training": {"reward": r.training_reward}})
                        for r in before.itertuples()]
    keys = ["sim", "method", "checkpoint_sha256", "scenario", "index"]
    paired = tracks[keys + ["success"]].merge(before[keys + ["success"]], on=keys, suffixes=("", "_before"))
    rows = []
    for (sim, method, scenario), g in in_protocol_order(paired.groupby(["sim", "method", "scenario"])):
        was, now = 100 * g["success_before"].astype(bool).mean(), 100 * g["success"].astype(bool).mean()
        rows.append({"Simulator": sim, "Method": method, "Scenario": scenario, "Paired tracks": len(g),
                     "S.R. before [%]": f"{was:.1f}", "S.R. now [%]": f"{now:.1f}", "Change [pp]": f"{now - was:+.1f}"})
    return pd.DataFrame(rows)


def methods_table() -> pd.DataFrame:
    """The registered deciders (``larl.deciders.REGISTRY``): what each needs and drives with."""
    return pd.DataFrame([{"`--decider`": f"`{name}`", "Method": info.label,
                          "Checkpoint": "yes" if info.checkpoint else "no",
                          "Language model": "yes" if info.llm else "no", "Planner": info.planner
                          if info.actions == "lateral" else "none (meta-actions)", "Actions": info.actions,
                          "Trained with": ", ".join(f"{k} = {v}" for k, v in info.training.items()
                                                            if v is not False and v != "") or "–"}  # off: not shown
                         for name, info in REGISTRY.items()])


def readable_pairs(tracks: pd.DataFrame) -> set[frozenset[str]]:
    """The method pairs the report's paired tables show: each method with lane keep and the rule decider on its
    planner (on the paper's where those two have no run on it), and a decider (and checkpoint) run on two
    planners with itself."""
    runs = tracks[["method", "decider", "planner", "checkpoint_sha256"]].drop_duplicates()
    baselines = runs[runs["decider"].isin(VARIANT_BASELINES)]
    pairs = set()
    for r in runs.itertuples():
        on_its_planner = baselines[baselines["planner"] == r.planner]
        if on_its_planner.empty:
            on_its_planner = baselines[baselines["planner"] == PlannerConfig().variant]
        itself = runs[(runs["decider"] == r.decider) & (runs["checkpoint_sha256"] == r.checkpoint_sha256)]
        pairs |= {frozenset((r.method, other)) for other in [*on_its_planner["method"], *itself["method"]]
                  if other != r.method}
    return pairs


def only_pairs(table: pd.DataFrame, pairs: set[frozenset[str]]) -> pd.DataFrame:
    """The rows of a :func:`paired_table` whose methods A and B form one of ``pairs`` (:func:`readable_pairs`)."""
    return table[[frozenset(ab) in pairs for ab in zip(table["A"], table["B"], strict=True)]]


def paired_table(tracks: pd.DataFrame, sim: str, scenarios: list[str],
                 against: set[str] | None = None) -> pd.DataFrame:
    """Every pair of methods on every scenario of ``sim``, over the tracks (seeds) both ran: success
    rates, the exact McNemar test on success, the mean progress difference with its 95 % paired
    bootstrap interval (:mod:`larl.stats`), and how many of each method's tracks succeeded with the
    ego standing ``LONG_STAND`` or more (caught in a jam). ``against``: only the pairs of a method
    outside it (A) with one in it (B)."""
    rows = []
    t = tracks[tracks["sim"] == sim]
    for scenario in scenarios:
        g = t[t["scenario"] == scenario]
        methods = sorted(dict.fromkeys(g["method"]), key=lambda m: not m.startswith("LA-RL"))  # LA-RL as A
        for i, first in enumerate(methods):
            for second in methods[i + 1:]:
                if against is not None and (first in against or second not in against):
                    continue
                a = g[g["method"] == first].set_index("index")
                b = g[g["method"] == second].set_index("index")
                common = sorted(set(a.index) & set(b.index))
                if len(common) < 2:
                    continue
                a, b = a.loc[common], b.loc[common]
                only_a, only_b, p = mcnemar_exact(a["success"].astype(bool).tolist(),
                                                  b["success"].astype(bool).tolist())
                mean, low, high = paired_difference(a["progress"], b["progress"])
                stood_a, stood_b = (int((side["success"].astype(bool) & (side["standing_time"] >= LONG_STAND)).sum())
                                    for side in (a, b))
                rows.append({"Scenario": scenario, "A": first, "B": second, "Paired tracks": len(common),
                             "S.R. A / B [%]": f"{100 * a['success'].mean():.1f} / {100 * b['success'].mean():.1f}",
                             "Only A / only B succeeded": f"{only_a} / {only_b}", "McNemar p": f"{p:.3g}",
                             "Δ progress A − B [m] [95% CI]": f"{mean:+.1f} [{low:+.1f}, {high:+.1f}]",
                             f"Succeeded, stood ≥ {LONG_STAND:g} s, A / B": f"{stood_a} / {stood_b}"})
    return pd.DataFrame(rows)


def seed_paired_frames(g: pd.DataFrame, scenarios: list[str]) -> list[pd.DataFrame]:
    """Every LA-RL method in ``g``, each training seed apart, against the planner-only deciders in ``g`` (lane keep
    and the rule decider, on any planner), per simulator and scenario (:func:`paired_table`'s columns, with the
    simulator and the training seed)."""
    planner_only = g[g["decider"].isin(VARIANT_BASELINES)]
    baselines, frames = set(planner_only["method"]), []
    for seed, learned in g[g["method"].str.startswith("LA-RL")].groupby("training_seed"):
        for sim in dict.fromkeys(learned["sim"]):
            rows = paired_table(pd.concat([learned, planner_only]), sim, scenarios, against=baselines)
            if not rows.empty:
                frames.append(rows.assign(**{"Simulator": sim, "Training seed": int(seed)}))
    return frames


def _seed_ordered(frames: list[pd.DataFrame], scenarios: list[str], keys: list[str]) -> pd.DataFrame:
    """``frames`` as one table sorted by ``keys`` (scenarios in protocol order), then A, B and the training seed,
    with those columns first."""
    if not frames:
        return pd.DataFrame()
    order = {scenario: i for i, scenario in enumerate(scenarios)}
    table = pd.concat(frames, ignore_index=True)
    table = table.sort_values([*keys, "A", "B", "Training seed"],
                              key=lambda column: column.map(order) if column.name == "Scenario" else column,
                              kind="stable")
    first = [*keys, "A", "Training seed", "B"]
    return table[first + [c for c in table.columns if c not in first]].reset_index(drop=True)


def variant_paired_table(every_traffic: pd.DataFrame, scenarios: list[str]) -> pd.DataFrame:
    """Under each traffic variant: every LA-RL method, each training seed apart, against lane keep and
    the rule decider run under the same variant (the planner-only deciders issue 16's acceptance
    names), per simulator and scenario, on the same seeds (:func:`paired_table`'s columns)."""
    frames = [frame.assign(**{"Traffic variant": traffic})
              for traffic, g in every_traffic[every_traffic["traffic"] != DEFAULT_TRAFFIC].groupby("traffic")
              for frame in seed_paired_frames(g, scenarios)]
    return _seed_ordered(frames, scenarios, ["Simulator", "Traffic variant", "Scenario"])


def seed_paired_table(every_seed: pd.DataFrame, scenarios: list[str]) -> pd.DataFrame:
    """Default traffic: each LA-RL method run with several training seeds on a scenario, every seed's checkpoint
    against lane keep and the rule decider on its planner (:func:`readable_pairs`), on the same tracks: the paired
    figures behind the across-seeds table (the simulators' paired tables hold seed 0's alone)."""
    several = every_seed.groupby(["sim", "method", "scenario"])["training_seed"].transform("nunique") > 1
    g = every_seed[several | every_seed["decider"].isin(VARIANT_BASELINES)]
    pairs = {sim: readable_pairs(runs) for sim, runs in every_seed.groupby("sim")}
    frames = [only_pairs(frame, pairs[frame["Simulator"].iloc[0]]) for frame in seed_paired_frames(g, scenarios)]
    return _seed_ordered([f for f in frames if not f.empty], scenarios, ["Simulator", "Scenario"])


def safety_table(directory: Path = SAFETY_DIR) -> pd.DataFrame:
    """Per simulator, decider and family of the safety suite: cases, the oracle's avoidable ones,
    and collisions in the avoidable and in the unavoidable cases."""
    files = sorted(Path(directory).glob("*.csv"))
    if not files:
        return pd.DataFrame()
    cases = pd.concat([pd.read_csv(f) for f in files])
    rows = []
    for (sim, decider, family), g in cases.groupby(["sim", "decider", "family"], sort=False):
        avoid = g[g["oracle_avoidable"]]
        rows.append({"Simulator": sim, "Decider": decider_label(decider), "Family": family,
                     "Cases": len(g), "Avoidable in lane (oracle)": len(avoid),
                     "Collisions, avoidable": int(avoid["collision"].sum()),
                     "Collisions, unavoidable": int(g[~g["oracle_avoidable"]]["collision"].sum()),
                     "Unsolvable steps": int(g["unsolvable_steps"].sum())})
    return pd.DataFrame(rows)


def taxonomy_table(tracks: pd.DataFrame, scenarios: list[str], dt: float = 0.2) -> pd.DataFrame:
    """Per method and scenario: tracks, failures and the failures of each class, with the physics
    checks beside them (tracks where any vehicle reversed, unsolvable steps, and survivable spawns
    that failed within ``EARLY_FAILURE``, successful tracks whose ego stood for ``LONG_STAND`` or more)."""
    rows = []
    order = {s: i for i, s in enumerate(scenarios)}
    for (method, scenario), g in sorted(tracks.groupby(["method", "scenario"]),
                                        key=lambda item: (item[0][0], order.get(item[0][1], len(order)))):
        failed = g[~g["success"]]
        counts = failed["failure_class"].value_counts()
        survivable = g["spawn_survivable"].astype(bool)
        early = (~g["success"]) & survivable & (g["success_steps"] * dt <= EARLY_FAILURE)
        stood = g["success"] & (g["standing_time"] >= LONG_STAND)
        rows.append({"Method": method, "Scenario": scenario, "Tracks": len(g),
                     "Unsurvivable seeds": int((~survivable).sum()), "Failed": len(failed),
                     **{name: int(counts.get(name, 0)) for name in CLASSES},
                     "Reversing tracks": int(g["reversing"].sum()),
                     "Unsolvable steps": int(g["unsolvable_steps"].sum()),
                     f"Survivable, failed ≤ {EARLY_FAILURE:g} s": int(early.sum()),
                     f"Succeeded, stood ≥ {LONG_STAND:g} s": int(stood.sum())})
    return pd.DataFrame(rows)


def _shared_sections(every_traffic: pd.DataFrame, every_seed: pd.DataFrame, tracks: pd.DataFrame,
                     agg: pd.DataFrame, runs: Path, out: Path) -> list[str]:
    """The tables across simulators: training seeds, the paper comparison, cross-simulator, safety suite,
    before/after, robustness."""
    lines = []
    seeds = seeds_table(every_seed)
    if not seeds.empty:
        lines += write_table("training_seeds", seeds, "Across training seeds (the other tables: seed 0)", out) + [""]
    seed_pairs = seed_paired_table(every_seed, list(DENSITY_LABELS) + list(SETTING_LABELS))
    if not seed_pairs.empty:
        lines += write_table("paired_seeds", seed_pairs, "Paired comparisons per training seed: each configuration "
                             "trained with several seeds, every seed's checkpoint against lane keep and the rule "
                             "decider on its planner on the same tracks (exact McNemar test on success, mean progress "
                             "difference with a 95% bootstrap interval)", out) + [""]
    lines += write_table("paper_comparison", paper_comparison_table(agg),
                         "The paper's reported rows (Tables II-III, quoted) beside larl's reproduced ones", out) + [""]
    cross = cross_sim_table(tracks)
    if not cross.empty:
        lines += write_table("cross_sim", cross, "Cross-simulator success rates (same seeds, same initial traffic)",
                             out) + [""]
    safety = safety_table(Path(runs).parent / SAFETY_DIR.name)
    if not safety.empty:
        lines += write_table("safety_suite", safety, "Safety suite: scripted cases per family (`make eval-safety`, "
                             "`larl.safety_suite`)", out) + [""]
    changes = before_after_table(tracks, Path(runs).parent / BEFORE_FILE.name)
    if not changes.empty:
        lines += write_table("before_after", changes, "Before and after the safety layer (paired over the same "
                             "seeds; before = metrics version 1, `python -m larl.before_after`)", out) + [""]
    hard = list(SETTING_LABELS)
    seed0 = every_traffic[every_traffic["training_seed"] == 0]
    robustness = robustness_table(seed0, hard)
    if not robustness.empty:
        lines += write_table("robustness", robustness, "Robustness: S.R. per traffic variant on the challenging "
                             "settings, and the paired change against the default traffic (`make eval-robustness`)",
                             out) + [""]
        lines += write_table("robustness_cross_sim", robustness_cross_sim(seed0, hard), "Robustness across "
                             "simulators: S.R. per traffic variant over the tracks run in both", out) + [""]
        figure = robustness_figure(seed0, hard, out)
        lines += [f"![{figure.stem}](eval/results/report/{figure.name})", ""]
    varied_pairs = variant_paired_table(every_traffic, list(DENSITY_LABELS) + hard)
    if not varied_pairs.empty:
        lines += write_table("paired_variants", varied_pairs, "Paired comparisons under each traffic variant: "
                             "LA-RL (each training seed) against lane keep and the rule decider on the same seeds "
                             "(exact McNemar test on success, mean progress difference with a 95% bootstrap "
                             "interval)", out) + [""]
    return lines


def intention_table(low: pd.DataFrame) -> pd.DataFrame:
    """Table IV layout from the low-density aggregate rows."""
    return pd.DataFrame([{"Method": r.method, "Left L.C.": round_mean(r.left_lc),
                          "Right L.C.": round_mean(r.right_lc), "Max. L.C.": r.max_lc,
                          f"Reversed ≤ {REVERSAL_WINDOW:g} s [% of L.C.]": f"{100 * r.reversed_share:.0f}",
                          "Lane keep [% of decisions]": f"{100 * r.keep_share:.0f}"} for r in low.itertuples()])


def efficiency_table(hard_rows: pd.DataFrame) -> pd.DataFrame:
    """Table V layout: the challenging settings' rows and the paper's quoted DiLu / ADRD ones."""
    rows = [{"Setting": SETTING_LABELS[r.scenario], "Method": r.method,
             "Avg. Dri. Time [s]": f"{r.avg_driving_time:.2f}", "Ctr. Eff. [s/decision]": f"{r.control_efficiency:.4f}"}
            for r in hard_rows.itertuples()]
    rows += [{"Setting": SETTING_LABELS[s], "Method": f"{m}, quoted, not reproduced",
              "Avg. Dri. Time [s]": f"{d:.2f}", "Ctr. Eff. [s/decision]": "< 1e-6" if e < 1e-5 else f"{e:.2f}"}
             for (m, s), (d, e) in OTHER_EFFICIENCY.items()]
    return pd.DataFrame(rows).sort_values(["Setting", "Method"], kind="stable")


def _simulator_sections(sim: str, agg: pd.DataFrame, tracks: pd.DataFrame, out: Path) -> list[str]:
    """One simulator's Tables II-V layouts, paired comparisons, taxonomy and figures."""
    three, hard = list(DENSITY_LABELS), list(SETTING_LABELS)
    a, t = agg[agg["sim"] == sim], tracks[tracks["sim"] == sim]
    lines = []
    table2 = metric_rows(a, three, DENSITY_LABELS, "Density")
    if not table2.empty:
        lines += write_table(f"table2_{sim}", table2, f"Table II layout, three-lane scenarios ({sim})", out) + [""]
    ablation = metric_rows(a[a["method"].str.startswith("LA-RL")], hard, SETTING_LABELS, "Setting")
    if not ablation.empty:
        lines += write_table(f"table3_ablation_{sim}", ablation, f"Table III layout, ablations ({sim})", out)
        if not a["method"].str.contains("simple reward").any():
            lines += ["", "LA-RL simple reward needs a checkpoint trained with `--reward simple`; rows appear "
                      "once such a run is evaluated."]
        lines += [""]
    low = a[a["scenario"] == "lane-3-density-1.0"]
    if not low.empty:
        lines += write_table(f"table4_lane_change_{sim}", intention_table(low),
                             f"Table IV layout, lane-change intention, low density ({sim})", out) + [""]
    lines += write_table(f"table5_control_efficiency_{sim}", efficiency_table(a[a["scenario"].isin(hard)]),
                         f"Table V layout, control efficiency ({sim})", out) + [""]
    every_pair = paired_table(tracks, sim, three + hard)
    if not every_pair.empty:
        every_pair.to_csv(out / f"paired_{sim}_all.csv", index=False)
        readable = only_pairs(every_pair, readable_pairs(t))
        lines += write_table(f"paired_{sim}", readable,
                             f"Paired comparisons on the same seeds ({sim}): exact McNemar test on success, mean "
                             "progress difference with a 95% bootstrap interval; each method against lane keep and "
                             "the rule decider on its planner, and against itself on another planner (every pair: "
                             f"`paired_{sim}_all.csv`)", out) + [""]
    lines += write_table(f"taxonomy_{sim}", taxonomy_table(t, three + hard),
                         f"Failure taxonomy: failed tracks by class ({sim}; `larl.taxonomy`)", out) + [""]
    for path in figures(a, t, sim, out):
        lines += [f"![{path.stem}](eval/results/report/{path.name})", ""]
    return lines


def build(runs: Path = RUNS, out: Path = REPORT, readme: Path | None = README, shortened: bool = False) -> list[str]:
    """Write every table and figure the runs allow, and the site; returns the report as Markdown lines."""
    every_traffic = load_tracks(runs, shortened)
    if every_traffic.empty:
        raise SystemExit(f"no evaluation runs under {runs}; run `make eval-sumo` / `make eval-cross` first")
    every_seed = every_traffic[every_traffic["traffic"] == DEFAULT_TRAFFIC]  # the paper's tables: default traffic
    tracks = table_tracks(every_seed)
    agg = aggregate(tracks)
    out.mkdir(parents=True, exist_ok=True)
    for stale in [f for suffix in (".md", ".csv", ".tex", ".png") for f in out.glob(f"*{suffix}")]:
        stale.unlink()  # a table the current runs no longer allow must not survive from older runs
    lines = ["Command: `make report` (`python -m larl.report`), from the runs in `eval/results/runs/` "
             "(each made by the `python -m larl.evaluate` command in its `summary.md`).", ""]
    lines += _shared_sections(every_traffic, every_seed, tracks, agg, runs, out)
    for sim in dict.fromkeys(agg["sim"]):
        lines += _simulator_sections(sim, agg, tracks, out)
    (out / "report.md").write_text("\n".join(lines) + "\n")  # the site reads it
    site = build_site(out, runs, tracks=tracks)
    where = site.relative_to(ROOT) if site.is_relative_to(ROOT) else site
    lines += [f"Static site (tables, track viewer, failure gallery): `{where}/index.html` "
              f"({site_size(site) / 1e6:.1f} MB)."]
    (out / "report.md").write_text("\n".join(lines) + "\n")
    splice(readme, "report", "\n".join(lines))
    splice(readme, "methods", "\n".join(markdown_table(methods_table())))
    print("\n".join(lines))
    return lines


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=Path, default=RUNS)
    parser.add_argument("--out", type=Path, default=REPORT)
    args = parser.parse_args(argv)
    build(args.runs, args.out, README if args.out.resolve() == REPORT.resolve() else None)


if __name__ == "__main__":
    main()

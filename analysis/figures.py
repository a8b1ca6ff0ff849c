"""Figure 5 (training curves and convergence), Figures 6-8 (metrics against each sweep),
and the sensitivity figure, as PNG and PDF with seaborn."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import seaborn as sns  # noqa: E402

from analysis.paper_numbers import PAPER_TABLE  # noqa: E402
from analysis.tables import COLUMN_TITLES, sweep_rows  # noqa: E402
from benchmark.metrics import PAPER_METRICS  # noqa: E402
from runner.methods import ALL_METHODS  # noqa: E402

# One colour per method in every figure (tab10 has one for each of the suite's methods).
class _Colours(dict):
    """Each method's colour; labels beyond the suite's methods (ablation variants, plug-ins)
    take the next colours of a wider palette, the same for the same label in every figure."""

    def __missing__(self, label: str):
        extra = sns.color_palette("tab20b", 20)
        self[label] = extra[sum(map(ord, label)) % len(extra)]
        return self[label]


METHOD_COLOURS = _Colours(zip(ALL_METHODS, sns.color_palette("tab10")))

SWEEP_TITLES = {"n_agents": "fleet size N_A (AUVs)", "auv_speed": "AUV speed (m/s)",
                "sonar_radius": "sonar radius R_s (m)"}
# y-axis labels with units (f1 is a share of the area's cells, f2 a sum over cells of an
# uncertainty in [0, 1], f3 a count of cells)
METRIC_AXES = {"exploration_rate": "f1 exploration (share of cells)", "uncertainty": "f2 uncertainty (sum over cells)",
               "detected_cells": "f3 detected cells (cells)", "targets_detected": "targets found (targets)"}
# Figures 6-8 show what the paper's figures show: targets found (its "detected targets"), f1, f2
SWEEP_FIGURE_METRICS = ("targets_detected", "exploration_rate", "uncertainty")
PAPER_MARKER = {"marker": "X", "s": 70, "color": "black", "zorder": 5, "label": "per_cmaddpg (paper, Tables 3-5)"}
# the sensitivity keys with their units
KEY_TITLES = {"eta": "eta, log-odds decay of unobserved cells (-)", "xi": "xi, detection threshold (-)",
              "obs_size": "L_o, observation side (cells)", "w_exploration": "w2, exploration weight (-)",
              "w_uncertainty": "w1, uncertainty weight (-)", "w_detection": "w3, detection weight (-)",
              "w_collision": "w4, collision weight (-)", "w_boundary": "w5, boundary weight (-)",
              "start_margin": "start margin (m)"}
FIGURE_NAMES = {"n_agents": "fig6_fleet_size", "auv_speed": "fig7_auv_speed", "sonar_radius": "fig8_sonar_radius"}


def _save(fig, out: Path, name: str) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for ext in ("png", "pdf"):
        tmp = out / f".{name}.tmp.{ext}"
        # no creation date in the PDF, so identical runs write identical bytes
        fig.savefig(tmp, dpi=120, bbox_inches="tight", metadata={"CreationDate": None} if ext == "pdf" else None)
        tmp.replace(out / f"{name}.{ext}")
        paths.append(out / f"{name}.{ext}")
    plt.close(fig)
    return paths


def _error_bars(g: pd.DataFrame) -> np.ndarray:
    """Asymmetric error bars from CI columns; 0 where undefined or lost to float rounding."""
    err = np.vstack([g["mean"] - g.ci_low, g.ci_high - g["mean"]])
    return np.maximum(np.nan_to_num(err), 0.0)


def smooth(values: np.ndarray, window: int) -> np.ndarray:
    return pd.Series(values).rolling(window, min_periods=1).mean().to_numpy()


CONVERGENCE_TOLERANCE = 0.05  # f1, absolute
CONVERGENCE_FINAL = 3  # evaluations averaged as a seed's final level
CONVERGENCE_AFTER = 3  # evaluations that must lie inside the band, from the converged one on


def seed_convergence(evaluated: pd.DataFrame, value: str = "eval_exploration_rate") -> tuple[int | None, str]:
    """The convergence rule on the evaluated curves, over seeds.

    A seed has converged at its first evaluation after which every evaluation lies within
    ``CONVERGENCE_TOLERANCE`` (f1) of its final level (the mean of its last
    ``CONVERGENCE_FINAL`` evaluations), provided at least ``CONVERGENCE_AFTER`` evaluations
    lie in that stretch. A method has converged when every seed has, at the latest seed's
    episode; else it has not converged within its budget. Returns the episode (1-based, or
    None) and the sentence the report prints.
    """
    last = int(evaluated.episode.max()) + 1 if len(evaluated) else 0
    episodes = []
    for _, g in evaluated.groupby("seed"):
        g = g.sort_values("episode")
        y = g[value].to_numpy(dtype=float)
        final = y[-CONVERGENCE_FINAL:].mean()
        outside = np.flatnonzero(np.abs(y - final) > CONVERGENCE_TOLERANCE)
        start = int(outside[-1] + 1) if len(outside) else 0
        if len(y) - start < CONVERGENCE_AFTER:
            return None, f"not converged within {last} episodes"
        episodes.append(int(g.episode.iloc[start]) + 1)
    if not episodes:
        return None, "no periodic evaluation"
    return max(episodes), f"converged by episode {max(episodes)} (every seed)"


def figure5(curves: pd.DataFrame, out: Path, paper: dict[str, int],
            levels: dict[str, float] | None = None) -> pd.DataFrame:
    """Left: the noise-free evaluated exploration rate f1 at the periodic evaluations (fixed
    seeds, ``eval_exploration_rate`` in ``curve.csv``); right: the training team return.
    Mean and 95% CI over seeds. Convergence episodes are read off the evaluated f1 where a
    method has periodic evaluations (a collapse shows there as what it is), else off the
    training return."""
    df = curves[curves.scenario == "default"].copy() if "scenario" in curves.columns else curves.iloc[:0]
    rows = []
    if df.empty:  # no learned method in the config: no training curves to draw
        return pd.DataFrame(columns=["method", "convergence_on", "convergence_episode", "converged",
                                     "paper_convergence_episode", "episodes"])
    window = max(1, int(df.episode.max()) // 20)
    df["smoothed_return"] = df.groupby(["method", "seed"]).team_return.transform(
        lambda x: smooth(x.to_numpy(), window))
    evaluated = df.dropna(subset=["eval_exploration_rate"]) if "eval_exploration_rate" in df else df.iloc[:0]
    fig, (ax_eval, ax_ret) = plt.subplots(1, 2, figsize=(12, 4.2))
    palette = {m: METHOD_COLOURS[m] for m in df.method.unique()}  # seaborn wants every hue level's key
    if not evaluated.empty:
        sns.lineplot(evaluated, x="episode", y="eval_exploration_rate", hue="method", palette=palette,
                     errorbar=("ci", 95), seed=0, marker="o", ax=ax_eval, legend=False)
    for k, (method, level) in enumerate(sorted((levels or {}).items())):  # the heuristics' f1, for reference
        ax_eval.axhline(level, ls=("--", "-.", ":", (0, (1, 3)))[k % 4], lw=1, color=METHOD_COLOURS[method],
                        label=f"{method} (test seeds)")
    if levels:
        ax_eval.legend(fontsize=7, loc="lower right", title="heuristics", title_fontsize=7)
    ax_eval.set_title("evaluated exploration rate f1 (noise-free, validation seeds)")
    ax_eval.set_ylabel(METRIC_AXES["exploration_rate"])
    sns.lineplot(df, x="episode", y="smoothed_return", hue="method", palette=palette, errorbar=("ci", 95),
                 seed=0, ax=ax_ret)  # seaborn's bootstrap bands are drawn afresh each call unless seeded
    for method, g in df.groupby("method"):
        ev = evaluated[evaluated.method == method]
        conv, verdict = seed_convergence(ev)
        if conv is not None:
            ax_eval.axvline(conv, ls=":", lw=1, color=palette[method])
        rows.append({"method": method, "convergence_on": "evaluated f1, every seed" if not ev.empty else "-",
                     "convergence_episode": conv, "converged": conv is not None, "verdict": verdict,
                     "seeds": int(g.seed.nunique()), "evaluations_per_seed": int(ev.groupby("seed").size().min())
                     if not ev.empty else 0,
                     "paper_convergence_episode": paper.get(method), "episodes": int(g.episode.nunique())})
    ax_ret.set_title("training team return" + (f" (moving average over {window} episodes)" if window > 1 else ""))
    ax_ret.set_ylabel("team return")
    for ax in (ax_eval, ax_ret):
        ax.set_xlabel("training episode")
        ax.xaxis.get_major_locator().set_params(integer=True)
    sns.move_legend(ax_ret, "upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8)
    fig.suptitle("Default scenario: mean and 95% CI over training seeds; dotted lines: convergence episodes "
                 "(where every seed converged)",
                 fontsize=10)
    _save(fig, out, "fig5_training_curves")
    return pd.DataFrame(rows)


def _metric_lines(ax, rows: pd.DataFrame, metric: str, xlabel: str, palette: dict | None = None) -> None:
    """One errorbar line per method of ``metric`` against the sweep value."""
    for method, g in rows[rows.metric == metric].groupby("method"):
        g = g.sort_values("value")
        ax.errorbar(g.value, g["mean"], yerr=_error_bars(g), marker="o", capsize=3, label=method,
                    color=palette[method] if palette else None)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(METRIC_AXES.get(metric, COLUMN_TITLES[metric]), fontsize=9)
    values = rows.value.dropna().unique()
    if xlabel.startswith("fleet size") or (len(values) and np.allclose(values, np.round(values))):
        ax.xaxis.get_major_locator().set_params(integer=True)
        if len(values) <= 6:
            ax.set_xticks(sorted(values))


def _legend_below(fig, axes) -> None:
    """One legend for the whole figure, below the panels (never on the data)."""
    handles = {}
    for ax in np.ravel(axes):
        for h, lab in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(lab, h)
    fig.legend(list(handles.values()), list(handles), loc="outside lower center", ncol=min(len(handles), 9),
               fontsize=9, frameon=False)


def sweep_figures(summary: pd.DataFrame, centres: dict[str, float], out: Path) -> None:
    """Figures 6-8: each paper metric against one sweep axis, one line per method."""
    for key, name in FIGURE_NAMES.items():
        rows = sweep_rows(summary, key, centres[key])
        if rows.empty or rows.value.nunique() < 2:
            continue
        fig, axes = plt.subplots(1, 3, figsize=(13, 4.2), layout="constrained")
        palette = METHOD_COLOURS
        paper = {v: vals for (k, v), vals in PAPER_TABLE.items() if k == key}  # (targets, f1, f2) per value
        for ax, metric in zip(axes, SWEEP_FIGURE_METRICS):
            _metric_lines(ax, rows, metric, SWEEP_TITLES[key], palette)
            column = {"targets_detected": 0, "exploration_rate": 1, "uncertainty": 2}[metric]
            ax.scatter(list(paper), [vals[column] for vals in paper.values()], **PAPER_MARKER)
        _legend_below(fig, axes)
        fig.suptitle(f"Paper metrics against {SWEEP_TITLES[key]}: mean and 95% bootstrap CI over runs "
                     "(learners: training seeds; heuristics: evaluation episodes)", fontsize=10)
        _save(fig, out, name)


def sensitivity_figure(summary: pd.DataFrame, out: Path, defaults: dict[str, float] | None = None) -> bool:
    """One row per sensitivity key: the methods' metrics at each swept value and, where
    ``defaults`` gives the key's value in the default scenario, at that value too."""
    rows = summary[summary.sweep.str.startswith("sensitivity:") | (summary.sweep == "default")]
    keys = sorted({s.split(":", 1)[1] for s in rows.sweep.unique() if s.startswith("sensitivity:")})
    if not keys:
        return False
    fig, axes = plt.subplots(len(keys), 3, figsize=(13, 3.0 * len(keys) + 0.8), squeeze=False, layout="constrained")
    for i, key in enumerate(keys):
        sub = rows[rows.sweep == f"sensitivity:{key}"]
        if defaults and key in defaults:  # the default scenario is the key's default point
            centre = rows[(rows.sweep == "default") & rows.method.isin(sub.method.unique())].copy()
            sub = pd.concat([sub, centre.assign(value=defaults[key])], ignore_index=True)
        for j, metric in enumerate(PAPER_METRICS):
            _metric_lines(axes[i, j], sub, metric, KEY_TITLES.get(key, key), METHOD_COLOURS)
    _legend_below(fig, axes)
    fig.suptitle("Sensitivity to the values the paper leaves open: one row per key, its default value included; "
                 "mean and 95% bootstrap CI over evaluation episodes", fontsize=10)
    _save(fig, out, "sensitivity")
    return True


def performance_profiles(profiles: dict[str, dict[str, tuple[np.ndarray, np.ndarray]]], taus: np.ndarray,
                         metric: str, out: Path) -> list[Path]:
    """rliable's performance profiles, one panel per unit of a run (learners: training
    seeds; heuristics: evaluation episodes), never pooled."""
    from rliable import plot_utils

    panels = [(title, p) for title, p in profiles.items() if p]
    fig, axes = plt.subplots(1, len(panels), figsize=(6.5 * len(panels), 4.2), squeeze=False)
    for ax, (title, prof) in zip(axes[0], panels):
        plot_utils.plot_performance_profiles(
            {m: v[0] for m, v in prof.items()}, taus, performance_profile_cis={m: v[1] for m, v in prof.items()},
            ax=ax, colors={m: METHOD_COLOURS[m] for m in prof}, xlabel=f"{COLUMN_TITLES.get(metric, metric)} ($\\tau$)",
            ylabel=r"fraction of runs with score $> \tau$", labelsize="medium", ticklabelsize="medium")
        ax.set_title(title, fontsize="medium")
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=3, frameon=False, fontsize="small")
    fig.suptitle("Performance profiles over every scenario each method ran (95% stratified bootstrap bands)",
                 fontsize="medium", y=1.02)
    return _save(fig, out, "performance_profiles")

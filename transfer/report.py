"""The transfer suite's report: a markdown table per family and one picture."""

from __future__ import annotations

from pathlib import Path
from typing import Any

__all__ = ["markdown", "plot"]


def _cell(mean: float, low: float) -> str:
    return f"{mean:.3f} (min {low:.3f})"


def _steps(value: float) -> str:
    """An expected number of steps: whole below a million, else in powers of ten."""
    if value == float("inf"):
        return "∞"
    return f"{value:.0f}" if value < 1e6 else f"{value:.1e}"


def markdown(data: dict[str, Any]) -> str:
    """The suite's results as markdown: per family, expert and every learner."""
    c = data["config"]
    lines = [
        "### Transfer suite",
        "",
        f"{c['train_layouts']} training layout(s) × {c['repetitions']} repetition(s) per "
        f"family, {c['test_layouts']} held-out layouts each; commit `{data['commit']}`, "
        f"command `{data['command']}`. A learner transfers (✓) when its mean success "
        f"within the horizon is ≥ {data['targets']['mean']} × the expert's and every "
        f"run's is ≥ {data['targets']['min']} × the expert's. Each cell: the mean over "
        "runs of the mean over held-out layouts (min over runs); expected steps: the "
        "median over layouts.",
    ]
    if "cpu_time_s" in data:
        lines[-1] += (
            f" Run time {data['wall_time_s']:.0f} s with {c['jobs']} worker(s), "
            f"{data['cpu_time_s']:.0f} s of CPU."
        )
    for name, fam in data["families"].items():
        expert = fam["expert"]["per_test"]
        mean = {k: sum(s[k] for s in expert) / len(expert) for k in ("l_phi", "greedy_l_phi")}
        lines += [
            "",
            f"#### {name} — {fam['description']}",
            "",
            f"Task `{fam['task']}`; demonstrations: {fam['demos']} of at most {fam['horizon']} "
            f"steps; success scored within {fam['test_horizon']} steps; "
            f"β = {fam['beta']}, γ = {fam['gamma']}; product states: train "
            f"{fam['train_states']}, test {min(fam['test_states'])}–{max(fam['test_states'])}"
            + (" (size transfer: reported, not held to the target)" if fam["size_transfer"] else "")
            + ".",
            "",
            "| agent | success within horizon | ratio to expert | L_φ | greedy L_φ "
            "| expected steps | transfers | fit (s) |",
            "|---|---|---|---|---|---|---|---|",
            f"| expert | {fam['expert']['within_horizon']:.3f} | 1 | {mean['l_phi']:.3f} | "
            f"{mean['greedy_l_phi']:.3f} | – | – | – |",
        ]
        for learner, res in fam["learners"].items():
            s = res["summary"]
            m, lo = s["mean"], s["min"]
            steps = m["expected_steps"]
            lines.append(
                f"| {learner} | {_cell(m['within_horizon'], lo['within_horizon'])} | "
                f"{s['ratio_to_expert']['mean']:.2f} (min {s['ratio_to_expert']['min']:.2f}) | "
                f"{_cell(m['l_phi'], lo['l_phi'])} | "
                f"{_cell(m['greedy_l_phi'], lo['greedy_l_phi'])} | "
                f"{_steps(steps)} | "
                f"{'✓' if s['transfers'] else '✗'} | {res['fit_time_s']:.1f} |"
            )
    return "\n".join(lines)


def plot(data: dict[str, Any], path: Path) -> Path:
    """Success within the horizon per learner (bars: mean over runs; ticks: each run), one
    panel per family, the expert as a line and the 0.9 × expert target dashed."""
    from gridworld.experiments import _plt, _save

    plt = _plt()
    fams = data["families"]
    fig, axes = plt.subplots(1, len(fams), figsize=(4.2 * len(fams), 3.6), squeeze=False)
    for ax, (name, fam) in zip(axes[0], fams.items(), strict=True):
        learners = list(fam["learners"])
        means = [fam["learners"][k]["summary"]["mean"]["within_horizon"] for k in learners]
        ax.bar(range(len(learners)), means, color="tab:blue", alpha=0.7)
        for x, k in enumerate(learners):
            runs = fam["learners"][k]["summary"]["per_run"]["within_horizon"]
            ax.plot([x] * len(runs), runs, "k_", markersize=10)
        expert = fam["expert"]["within_horizon"]
        ax.axhline(expert, color="tab:green", label="expert")
        ax.axhline(
            data["targets"]["mean"] * expert, color="tab:green", ls="--", label="0.9 × expert"
        )
        ax.set_xticks(range(len(learners)), learners, rotation=60, ha="right", fontsize=8)
        ax.set_ylim(0, 1.05)
        ax.set_title(name, fontsize=10)
        ax.set_ylabel(f"success within {fam['test_horizon']} steps")
    axes[0][0].legend(fontsize=8, loc="lower left")
    fig.tight_layout()
    return _save(fig, path)

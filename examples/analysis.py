"""Analysis of an acrl run, and of a study, in pandas and matplotlib: a starting point to copy.

It loads a run folder's `summary.json` and its recording (every segment, `recording.mcap` then
`recording-<generation>.mcap`, read as one; every topic, one DataFrame per topic, decoded by
`mcap-ros2-support` from the recording's ros2msg/CDR messages), computes the
paper's MAEs from `/joint_state` beside the figures `summary.json` gives, and draws the paper's
Figure 2 from the recording: the accumulated reward, the target and actual angle with the
threshold band, and the policy's mu and sigma, over the ticks. Given a study folder (`acrl
study --out DIR`), it also loads `trials.csv` and `curves.csv` and draws the learning curves.

    python examples/analysis.py --run runs/NAME [--study runs/study] [--out DIR]

The packages are pinned in python/requirements.txt.
"""

import argparse
import json
import sys
import tomllib
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only: no display needed
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402
from mcap_ros2.reader import read_ros2_messages  # noqa: E402

TOPICS = ["/joint_state", "/action", "/reward", "/features", "/emg", "/feedback", "/status"]
# Header flags (shared/src/messages.rs): the run's closing sample and the warm-up round carry
# no tick's data.
END, WARMUP = 1, 2
# The paper's Delta theta_max, for a run folder without config.toml.
PAPER_THRESHOLD = 0.1


def need(path: Path, what: str) -> Path:
    """`path` if it is a file; otherwise stop with a message naming it."""
    if not path.is_file():
        sys.exit(f"analysis.py: {path}: no such file ({what})")
    return path


def load_summary(run: Path) -> dict:
    path = need(run / "summary.json", "the summary acrl run writes at the end")
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as e:
        sys.exit(f"analysis.py: {path}: not JSON: {e}")


def load_threshold(run: Path) -> float:
    """The run's reward.threshold, from its resolved configuration."""
    path = run / "config.toml"
    if not path.is_file():
        return PAPER_THRESHOLD
    return tomllib.loads(path.read_text()).get("reward", {}).get("threshold", PAPER_THRESHOLD)


def flatten(msg) -> dict:
    """A decoded message as one row: arrays (EMG's `raw`, the features' `active`) become
    columns `raw_0`, `raw_1`, ..."""
    row = {}
    for name in msg.__slots__:  # the fields, in the definition's order
        value = getattr(msg, name)
        if isinstance(value, (list, tuple)):
            row.update({f"{name}_{i}": v for i, v in enumerate(value)})
        else:
            row[name] = value
    return row


def segments(run: Path) -> list[Path]:
    """The run's recording, segment by segment in the order written: each recorder process
    (the first, a restarted one, a resumed run's) writes one, and each tick is in exactly one."""

    def order(p: Path):
        """`recording.mcap` first, then `recording-<generation>[-<part>].mcap` in that order."""
        if p.name == "recording.mcap":
            return (-1, 0)
        numbers = p.stem.removeprefix("recording-").split("-")
        if len(numbers) > 2 or not all(n.isdigit() for n in numbers):
            return None
        return (int(numbers[0]), int(numbers[1]) if len(numbers) == 2 else 0)

    found = [p for p in run.glob("recording*.mcap") if order(p) is not None]
    return sorted(found, key=order)


def load_recording(paths: list[Path]) -> dict[str, pd.DataFrame]:
    """Every topic of the recording's segments as a DataFrame: the message's fields plus the
    MCAP log and publish times, in the order recorded."""
    rows: dict[str, list] = {t: [] for t in TOPICS}
    for path in paths:
        try:
            for m in read_ros2_messages(str(path), topics=TOPICS):
                row = flatten(m.ros_msg)
                row["log_time_ns"], row["publish_time_ns"] = m.log_time_ns, m.publish_time_ns
                rows[m.channel.topic].append(row)
        except Exception as e:  # the mcap readers raise their own kinds; any means a bad file
            sys.exit(f"analysis.py: {path}: not a readable acrl recording: {e}")
    return {topic: pd.DataFrame(r) for topic, r in rows.items()}


def per_tick(frames: dict[str, pd.DataFrame]) -> pd.DataFrame:
    """One row per tick (the header's `seq`): each joint's theta and target sensed at its start
    (`theta_0`, `target_0`, ...), the arm's reward of the tick (the mean of its joints') and
    each joint's a, mu and sigma; `error`, the arm's tracking error, is the mean over the
    joints of |theta - target|; `theta`, `target`, `mu` and `sigma` are the first joint's.
    The closing and warm-up samples are left out."""

    def ticks(topic):
        df = frames[topic]
        if df.empty:
            sys.exit(f"analysis.py: the recording has no {topic} message")
        df = df[(df["flags"] & (END | WARMUP)) == 0]
        return df.drop_duplicates("seq", keep="last").set_index("seq")

    js, reward, action = ticks("/joint_state"), ticks("/reward"), ticks("/action")
    joints = int(js["joints"].max())
    each = lambda df, name: [f"{name}_{j}" for j in range(joints)]  # noqa: E731
    t = js[each(js, "theta") + each(js, "target")].copy()
    t["error"] = sum((t[f"theta_{j}"] - t[f"target_{j}"]).abs() for j in range(joints)) / joints
    t = t.join(reward[each(reward, "total")].mean(axis=1).rename("reward"))
    t = t.join(action[each(action, "a") + each(action, "mu") + each(action, "sigma")])
    for name in ["theta", "target", "mu", "sigma"]:
        t[name] = t[f"{name}_0"]
    t.index.name = "tick"
    return t.sort_index()


def maes(t: pd.DataFrame, steps: int) -> dict[str, float]:
    """The paper's MAEs as the arm computes them (processes/arm/src/tracking.rs), of the arm's
    error: over every tick, and over the last 10k and 5k of the run's `steps` (all of them in
    a shorter run)."""
    error = t["error"]
    window = lambda w: error[error.index >= steps - w].sum() / max(min(steps, w), 1)  # noqa: E731
    return {"mae_all": error.mean(), "mae_last10k": window(10_000), "mae_last5k": window(5_000)}


def figure2(t: pd.DataFrame, threshold: float, title: str, path: Path) -> None:
    """The paper's Figure 2 (the Rust one is analysis/src/plots/figure2.rs)."""
    fig, ax = plt.subplots(4, 1, figsize=(12, 14), sharex=True)
    ax[0].plot(t.index, t["reward"].fillna(0).cumsum(), color="tab:blue")
    ax[0].set(title="Total accumulated reward", ylabel="reward")
    ax[1].plot(t.index, t["target"], color="0.67", lw=2, label="target angle")
    ax[1].plot(t.index, t["theta"], color="0.16", lw=1, label="learning agent angle")
    for sign in (1, -1):
        ax[1].plot(t.index, t["target"] + sign * threshold, color="0.67", ls=":", lw=1,
                   label=f"threshold ±{threshold} rad" if sign > 0 else None)
    ax[1].set(title="Actual and follow angle", ylabel="angle (rad)")
    ax[1].legend(loc="upper right")
    # mu and sigma drive the tick's action: carried forward over a tick without one.
    ax[2].plot(t.index, t["mu"].ffill(), color="tab:red")
    ax[2].set(title="Agent mean (mu)", ylabel="mu (rad)")
    ax[3].plot(t.index, t["sigma"].ffill(), color="tab:green")
    ax[3].set(title="Agent standard deviation (sigma)", ylabel="sigma (rad)", xlabel="time step")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def learning_curves(curves: pd.DataFrame, path: Path) -> None:
    """MAE per window of each condition: the mean over the trials and the band of one sd."""
    fig, ax = plt.subplots(figsize=(10, 6))
    keys = ["point", "condition"] if curves["point"].nunique() > 1 else ["condition"]
    for key, g in curves.groupby(keys):
        label = " ".join(map(str, key)) if isinstance(key, tuple) else str(key)
        stats = g.groupby("window_end_step")["mae"].agg(["mean", "std"]).fillna({"std": 0})
        ax.plot(stats.index, stats["mean"], label=label)
        ax.fill_between(stats.index, stats["mean"] - stats["std"], stats["mean"] + stats["std"], alpha=0.2)
    ax.set(title="Learning curves (mean and one sd over the trials)", xlabel="time step",
           ylabel="MAE over the window (rad)")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def analyse_run(run: Path, out: Path) -> None:
    summary = load_summary(run)
    need(run / "recording.mcap", "the run's recording; runs with --no-record have none")
    frames = load_recording(segments(run))
    print(f"run {summary.get('run')}: {summary.get('mode')}, {summary.get('steps')} steps, "
          f"reward {summary.get('reward')}, seed {summary.get('seed')}")
    recorded = summary.get("recording", {}).get("messages", {})
    for topic, df in frames.items():
        print(f"  {topic:<14} {len(df):>8} messages (summary.json: {recorded.get(topic[1:], '-')})")

    t = per_tick(frames)
    print(f"  ticks          {len(t):>8} (joint states without the closing one)")
    steps = summary.get("steps") or len(t)
    for key, value in maes(t, steps).items():
        theirs = summary.get(key)
        diff = f", difference {abs(value - theirs):.1e}" if theirs is not None else ""
        print(f"  {key:<14} {value:.17g} (summary.json: {theirs}{diff})")
    threshold = load_threshold(run)
    on_target = t["error"].le(threshold).mean()
    print(f"  reward         {t['reward'].sum():.3f} accumulated, {on_target:.1%} of ticks on target")

    path = out / "figure2.png"
    title = f"{summary.get('run')}: {summary.get('reward')} reward, from its recording"
    figure2(t, threshold, title, path)
    print(f"wrote {path}")


def load_csv(path: Path, columns: list[str]) -> pd.DataFrame:
    """A study's CSV, with the columns the analysis uses."""
    df = pd.read_csv(need(path, "acrl study --out DIR writes it"))
    missing = [c for c in columns if c not in df.columns]
    if missing:
        sys.exit(f"analysis.py: {path}: no column {', '.join(missing)}")
    return df


def analyse_study(study: Path, out: Path) -> None:
    trials = load_csv(study / "trials.csv", ["condition", "mae_last5k"])
    curves = load_csv(study / "curves.csv", ["point", "condition", "window_end_step", "mae"])
    print(f"study {study}: {len(trials)} trials, {len(curves)} curve windows")
    table = trials.groupby("condition")["mae_last5k"].agg(["count", "mean", "std"])
    print(table.to_string(float_format=lambda v: f"{v:.4f}"))
    path = out / "learning_curves.png"
    learning_curves(curves, path)
    print(f"wrote {path}")


def main() -> None:
    parser = argparse.ArgumentParser(
        description="Load an acrl run (summary.json, recording.mcap) and optionally a study "
        "(trials.csv, curves.csv) into pandas; draw the paper's Figure 2 and the learning curves.")
    parser.add_argument("--run", type=Path, required=True, help="a run folder (acrl run --out DIR)")
    parser.add_argument("--study", type=Path, help="a study folder (acrl study --out DIR)")
    parser.add_argument("--out", type=Path, help="where the PNG files go (default: the run folder)")
    args = parser.parse_args()
    out = args.out or args.run
    for name in ["trials.csv", "curves.csv"] if args.study else []:  # fail before the long part
        need(args.study / name, "acrl study --out DIR writes it")
    out.mkdir(parents=True, exist_ok=True)
    analyse_run(args.run, out)
    if args.study:
        analyse_study(args.study, out)


if __name__ == "__main__":
    main()

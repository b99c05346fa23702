"""``wdtgen train-pirl`` and ``wdtgen pirl-results``: physics-informed RL of the global policy."""

from __future__ import annotations

import click

from ..errors import ConfigError
from .options import maps_dir_option


def _need_torch() -> None:
    try:
        import torch  # noqa: F401
    except ImportError:
        raise ConfigError(
            "PIRL training needs PyTorch: install the optional extra, pip install 'wdtgen[pirl]'"
        ) from None


def _maps(spec: str, maps_dir) -> tuple[str, ...]:
    from ..floorplan import expand_map_range, study_map_name

    return tuple(study_map_name(m, maps_dir) for m in expand_map_range(spec))


@click.command("train-pirl")
@click.option(
    "--stores",
    "stores_dir",
    type=click.Path(file_okay=False),
    default=None,
    help="Folder of <map>.zarr stores (wdtgen build).",
)
@click.option(
    "--test-field",
    is_flag=True,
    help="Use the geometric TEST field on the floorplans instead of stores "
    "(not ray-traced data; for demos and CI).",
)
@click.option(
    "--maps",
    "maps_spec",
    default="A..O",
    show_default=True,
    help="Training maps in order: study labels (A..O -> Gibson name when present, else "
    "synth-A..O), ranges like synth-A..synth-O, or comma lists.",
)
@maps_dir_option
@click.option(
    "--reward",
    type=click.Choice(["pirl", "nprl", "no-snr", "no-ls", "pirl-printed"]),
    default="pirl",
    show_default=True,
    help="pirl: the study's cost equation; nprl: distance only (with rotation "
    "training); no-snr / no-ls: ablations; pirl-printed: the paper's printed "
    "piecewise reward.",
)
@click.option(
    "--env",
    "env_kind",
    type=click.Choice(["nav", "standin"]),
    default="nav",
    show_default=True,
    help="nav: the full hierarchical navigation task; standin: the "
    "fast noise-free stand-in of wdtgen.pirl.env.",
)
@click.option(
    "--targets",
    "targets_per_map",
    type=int,
    default=10,
    show_default=True,
    help="Targets per map (LOS first, then first-order, then higher-order NLOS).",
)
@click.option(
    "--max-episodes", type=int, default=1000, show_default=True, help="Episode cap per task."
)
@click.option(
    "--n-envs",
    type=int,
    default=4,
    show_default=True,
    help="Parallel environments (episodes per batch).",
)
@click.option(
    "--rotation/--no-rotation", default=None, help="Rotation training (default: on for nprl only)."
)
@click.option(
    "--max-actions", type=int, default=2000, show_default=True, help="Local-action cap per episode."
)
@click.option(
    "--start",
    type=click.Choice(["random", "fixed"]),
    default="random",
    show_default=True,
    help="Episode start: a seeded random free position and heading (so the policy must read "
    "W(p) rather than memorise one path per task) or the map's fixed start.",
)
@click.option("--seed", type=int, default=0, show_default=True, help="Run seed.")
@click.option(
    "--smoke",
    is_flag=True,
    help="Tiny CI budget: 2 targets of the first map, 6 episodes each, 400 actions.",
)
@click.option("--resume", is_flag=True, help="Continue the run in -o from its checkpoint.")
@click.option(
    "--max-updates",
    type=int,
    default=None,
    help="Stop (with a checkpoint) after this many PPO updates in this call.",
)
@click.option(
    "-o",
    "--output",
    "out_dir",
    required=True,
    type=click.Path(file_okay=False),
    help="Run folder: checkpoint.pt, <reward>.pt, episodes.csv, updates.csv, "
    "tasks.csv, config.json.",
)
def train_pirl_cmd(stores_dir, test_field, maps_spec, maps_dir, reward, env_kind,
                   targets_per_map, max_episodes, n_envs, rotation, max_actions, start, seed,
                   smoke, resume, max_updates, out_dir):  # fmt: skip
    """Train the PIRL global navigation policy with PPO on the sequential task protocol.

    Example: wdtgen train-pirl --stores stores/ --maps A..O --reward pirl -o runs/pirl

    Interrupt at any time; `--resume` continues bit-identically from the last checkpoint.
    Evaluate with: wdtgen evaluate --policy runs/pirl/pirl.pt --stores stores/ --maps P..U
    """
    _need_torch()
    import torch

    from ..pirl.rewards import RewardConfig
    from ..pirl.train import TrainConfig, Trainer, smoke_config

    torch.set_num_threads(1)
    maps = _maps(maps_spec, maps_dir)
    if not stores_dir and not test_field:
        raise ConfigError("give --stores DIR (holding <map>.zarr) or --test-field")
    common = dict(stores_dir=stores_dir, test_field=bool(test_field), env=env_kind,
                  reward=RewardConfig(kind=reward), rotation=rotation, seed=seed,
                  random_start=start == "random")  # fmt: skip
    if smoke:
        cfg = smoke_config(maps=maps[:1], **common)
    else:
        cfg = TrainConfig(maps=maps, targets_per_map=targets_per_map, max_episodes=max_episodes,
                          n_envs=n_envs, max_actions=max_actions, **common)  # fmt: skip
    if test_field:
        click.echo("NOTE: --test-field: training on the geometric TEST field (not ray-traced "
                   "data)", err=True)  # fmt: skip
    trainer = Trainer(cfg, out_dir, resume=resume, progress=lambda s: click.echo(s, err=True))
    st = trainer.train(max_updates=max_updates)
    finished = st["stage"] >= len(trainer.schedule)
    word = "finished" if finished else "stopped"
    click.echo(
        f"{word}: {st['episodes_total']} episodes, {st['updates']} updates, "
        f"{st['seconds']:.1f} s; policy {trainer.policy_file}"
    )


@click.command("pirl-results")
@click.option("--runs", "runs", multiple=True, required=True, type=click.Path(file_okay=False,
              exists=True), help="Training run folders (train-pirl -o); repeat.")  # fmt: skip
@click.option(
    "--eval",
    "eval_dirs",
    multiple=True,
    type=click.Path(file_okay=False, exists=True),
    help="Folder written by `wdtgen evaluate` (summary.csv) for the zero-shot and ablation "
    "tables; repeat to merge several.",
)
@click.option(
    "--stores",
    "stores_dir",
    type=click.Path(file_okay=False),
    default=None,
    help="Stores for the interpretability positions (else the geometric TEST field).",
)
@click.option(
    "--map",
    "map_name",
    default="synth-P",
    show_default=True,
    help="Map of the interpretability positions.",
)
@click.option(
    "-o",
    "--output",
    "out",
    default="docs/results.md",
    show_default=True,
    type=click.Path(dir_okay=False),
    help="Markdown file to write (plots beside it).",
)
@click.option(
    "--note",
    "notes",
    multiple=True,
    help="Provenance remark printed with the "
    "zero-shot tables (e.g. where an evaluation folder came from); repeatable.",
)
def pirl_results_cmd(runs, eval_dirs, stores_dir, map_name, out, notes):
    """Write the PIRL experiment tables (docs/results.md) from training runs and an evaluation."""
    _need_torch()
    from ..pirl.results import write_results

    path = write_results(
        list(runs), list(eval_dirs), out, stores_dir=stores_dir, map_name=map_name, notes=notes
    )
    click.echo(f"wrote {path}")

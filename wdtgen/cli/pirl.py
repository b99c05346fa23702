"""``wdtgen train-pirl`` and ``wdtgen pirl-results``: physics-informed RL of the global policy."""

from __future__ import annotations

import click

from ..errors import ConfigError
from .options import (
    config_file_option,
    map_names,
    maps_dir_option,
    output_option,
    set_option,
    stores_option,
    test_field_option,
)


def _need_torch() -> None:
    try:
        import torch  # noqa: F401
    except ImportError:
        raise ConfigError(
            "PIRL training needs PyTorch: install the optional extra, pip install 'wdtgen[pirl]'"
        ) from None


@click.command("train-pirl")
@stores_option("Folder of <map>.zarr stores (wdtgen build).")
@test_field_option(
    "Use the geometric TEST field on the floorplans instead of stores "
    "(not ray-traced data; for demos and CI)."
)
@click.option(
    "--maps",
    "maps_spec",
    default=None,
    help="Training maps in order: study labels (A..O -> the Gibson maps when --maps-dir has "
    "them, else synth-A..O), ranges like synth-A..synth-O, or comma lists.  [default: A..O]",
)
@maps_dir_option
@click.option(
    "--reward",
    type=click.Choice(["pirl", "nprl", "no-snr", "no-ls", "pirl-printed"]),
    default=None,
    help="pirl: the study's cost equation (default); nprl: distance only (with rotation "
    "training); no-snr / no-ls: the ablations; pirl-printed: the printed piecewise reward.",
)
@click.option(
    "--targets",
    "targets_per_map",
    type=int,
    default=None,
    help="Targets per map (LOS first, then first-order, then higher-order NLOS) [10].",
)
@click.option("--max-episodes", type=int, default=None, help="Episode cap per task [1000].")
@click.option(
    "--n-envs", type=int, default=None, help="Robots per batch (episodes side by side) [8]."
)
@click.option(
    "--rotation/--no-rotation", default=None, help="Rotation training (default: on for nprl only)."
)
@click.option(
    "--max-actions", type=int, default=None, help="Local-action cap per training episode [500]."
)
@click.option(
    "--start",
    type=click.Choice(["random", "fixed"]),
    default=None,
    help="Episode start: a seeded random free position and heading (default; so the policy "
    "must read W(p) rather than memorise one path per task) or the map's fixed start.",
)
@click.option("--seed", type=int, default=None, help="Run seed [0].")
@config_file_option("A TOML file of training settings (e.g. the config.toml of a run).")
@set_option("Override one setting, e.g. --set ppo.lr=1e-4 or --set nav.robot_radius_m=0.12.")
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
@output_option(
    "dir",
    "Run folder: checkpoint.pt, <reward>.pt, episodes.csv, updates.csv, "
    "tasks.csv, config.json, config.toml.",
    dest="out_dir",
)
def train_pirl_cmd(
    stores_dir,
    test_field,
    maps_spec,
    maps_dir,
    reward,
    targets_per_map,
    max_episodes,
    n_envs,
    rotation,
    max_actions,
    start,
    seed,
    config_file,
    sets,
    smoke,
    resume,
    max_updates,
    out_dir,
):
    """Train the PIRL global navigation policy with PPO on the sequential task protocol, in the
    product's navigation environment (mapping, planner, noise; the sensors of evaluation).

    \b
    Example: wdtgen train-pirl --stores stores/ --maps A..O --reward pirl -o runs/pirl
    Interrupt at any time; `--resume` continues bit-identically from the last checkpoint.
    Evaluate with: wdtgen evaluate --policy runs/pirl/pirl.pt --stores stores/ --maps P..U
    """
    _need_torch()
    import torch

    from ..configuration import from_dict, load_toml, parse_overrides, replace_dotted, to_dict
    from ..pirl.train import Trainer
    from ..pirl.train_config import TrainConfig, smoke_config

    torch.set_num_threads(1)
    base = load_toml(config_file) if config_file else {}
    default = smoke_config() if smoke else TrainConfig(test_field=True)
    data = {**to_dict(default), **base}
    if not base:
        data["test_field"] = False
    if stores_dir is not None:
        data["stores_dir"], data["test_field"] = stores_dir, False
    if test_field:
        data["test_field"], data["stores_dir"] = True, None
    if maps_spec is not None or not base:
        maps = tuple(map_names(maps_spec or "A..O", maps_dir))
        data["maps"] = list(maps[:1] if smoke else maps)
    if not data.get("stores_dir") and not data.get("test_field"):
        raise ConfigError("give --stores DIR (holding <map>.zarr) or --test-field")
    for key, value in (
        ("targets_per_map", targets_per_map),
        ("max_episodes", max_episodes),
        ("n_envs", n_envs),
        ("rotation", rotation),
        ("seed", seed),
    ):
        if value is not None:
            data[key] = value
    if reward is not None:
        data["reward"]["kind"] = reward
    if max_actions is not None:
        data["nav"]["max_actions"] = max_actions
    if start is not None:
        data["random_start"] = start == "random"
    cfg = replace_dotted(from_dict(TrainConfig, data), parse_overrides(sets))
    if cfg.test_field:
        click.echo(
            "NOTE: --test-field: training on the geometric TEST field (not ray-traced data)",
            err=True,
        )
    test_scene = None
    if cfg.test_field:
        from ..testing.navfield import geometric_scene as test_scene
    trainer = Trainer(
        cfg,
        out_dir,
        resume=resume,
        progress=lambda s: click.echo(s, err=True),
        test_scene=test_scene,
    )
    st = trainer.train(max_updates=max_updates)
    finished = st["stage"] >= len(trainer.schedule)
    word = "finished" if finished else "stopped"
    click.echo(
        f"{word}: {st['episodes_total']} episodes, {st['updates']} updates, "
        f"{st['seconds']:.1f} s; policy {trainer.policy_file}"
    )


@click.command("pirl-results")
@click.option(
    "--runs",
    "runs",
    multiple=True,
    required=True,
    type=click.Path(file_okay=False, exists=True),
    help="Training run folders (train-pirl -o); repeat.",
)
@click.option(
    "--eval",
    "eval_dirs",
    multiple=True,
    type=click.Path(file_okay=False, exists=True),
    help="Folder written by `wdtgen evaluate` (summary.csv) for the zero-shot and ablation "
    "tables; repeat to merge several.",
)
@click.option(
    "--secondary-eval",
    "secondary_dirs",
    multiple=True,
    type=click.Path(file_okay=False, exists=True),
    help="Evaluation folders of the second, larger test (the procedural catalogue); repeat.",
)
@stores_option("Stores for the interpretability positions (else the geometric TEST field).")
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
def pirl_results_cmd(runs, eval_dirs, secondary_dirs, stores_dir, map_name, out, notes):
    """Write the PIRL experiment tables (docs/results.md) from training runs and evaluations:
    the Gibson split as the main tables (--eval), the procedural catalogue second
    (--secondary-eval)."""
    _need_torch()
    from ..study.pirl_report import write_results
    from ..testing.navfield import geometric_scene

    path = write_results(
        list(runs),
        list(eval_dirs),
        out,
        stores_dir=stores_dir,
        map_name=map_name,
        notes=notes,
        secondary_dirs=list(secondary_dirs),
        test_scene=geometric_scene,
    )
    click.echo(f"wrote {path}")

"""``wdtgen evaluate``: navigation baselines and checkpoints on the study protocol."""

from __future__ import annotations

import click


def _maps(spec: str, maps_dir) -> list[str]:
    from ..floorplan import expand_map_range, study_map_name

    return [study_map_name(m, maps_dir) for m in expand_map_range(spec)]


@click.command("evaluate")
@click.option(
    "--policy",
    "policies",
    multiple=True,
    required=True,
    metavar="NAME|CHECKPOINT",
    help="oracle, wan, vslam, random, or a checkpoint file (a .npz link-state "
    "classifier for wan, or a PIRL checkpoint). Repeat to compare policies.",
)
@click.option(
    "--stores",
    "stores_dir",
    type=click.Path(file_okay=False, exists=True),
    default=None,
    help="Folder of <map>.zarr stores. Without it the geometric TEST "
    "field (not ray-traced data) is used on the floorplans.",
)
@click.option(
    "--maps",
    "maps_spec",
    default="P..U",
    show_default=True,
    help="Test maps: study labels (P..U -> Gibson name when present, else synth-P..U), "
    "ranges like synth-P..synth-U, or comma lists.",
)
@click.option(
    "--train-maps",
    "train_spec",
    default="A..O",
    show_default=True,
    help="Maps whose stores train the wan link-state classifier.",
)
@click.option("--seeds", type=int, default=20, show_default=True, help="Seeds per target.")
@click.option(
    "--targets",
    "n_targets",
    type=int,
    default=10,
    show_default=True,
    help="Targets per map for the geometric test field (stores bring their own).",
)
@click.option(
    "--maps-dir",
    type=click.Path(file_okay=False),
    default=None,
    envvar="WDTGEN_MAPS_DIR",
    help="Folder of Gibson maps (for study labels).",
)
@click.option(
    "--max-actions", type=int, default=2000, show_default=True, help="Action cap per episode."
)
@click.option("--no-noise", is_flag=True, help="Disable actuation and odometry noise.")
@click.option(
    "-o",
    "--output",
    "out_dir",
    required=True,
    type=click.Path(file_okay=False),
    help="Folder for episodes.csv, summary.csv, results.md, npl_spl.png and "
    "trajectories_<map>.png.",
)
def evaluate_cmd(
    policies,
    stores_dir,
    maps_spec,
    train_spec,
    seeds,
    n_targets,
    maps_dir,
    max_actions,
    no_noise,
    out_dir,
):
    """Evaluate navigation policies: NPL, SPL and success per map and target category.

    Example: wdtgen evaluate --policy oracle --policy wan --policy vslam --stores stores/
    --maps P..U --seeds 20 -o results/
    """
    from ..nav.evaluate import evaluate
    from ..nav.sim import NavConfig

    config = NavConfig(max_actions=max_actions)
    if no_noise:
        config = config.noise_free()
    maps = _maps(maps_spec, maps_dir)
    train = _maps(train_spec, maps_dir) if any(p == "wan" for p in policies) else []
    evaluate(
        list(policies),
        maps,
        seeds,
        out_dir,
        stores_dir=stores_dir,
        train_maps=train,
        config=config,
        n_targets=n_targets,
        log=lambda s: click.echo(s, err=True),
    )
    click.echo(f"wrote {out_dir}/results.md, summary.csv, episodes.csv and plots")

"""``wdtgen evaluate``: navigation policies on the study protocol."""

from __future__ import annotations

import click

from .options import (
    config_file_option,
    map_names,
    output_option,
    set_option,
    stores_option,
    test_field_option,
)


@click.command("evaluate")
@click.option(
    "--policy",
    "policies",
    multiple=True,
    metavar="NAME|CHECKPOINT",
    help="oracle, heading-oracle / bearing-oracle (diagnostics of the stack), wan, wan-aoa "
    "(wan following the AoA in higher-order NLOS too), vslam, random, or a checkpoint (a .npz "
    "link-state classifier for wan, a PIRL .pt). Repeat to compare policies.",
)
@stores_option("Folder of <map>.zarr stores (built by `wdtgen build`).")
@test_field_option(
    "Use the geometric TEST field on the floorplans instead of stores (not ray-traced "
    "data; for tests and demos)."
)
@click.option(
    "--maps",
    "maps_spec",
    default=None,
    help="Test maps: study labels (P..U -> the Gibson maps when --maps-dir has them, else "
    "synth-P..synth-U), ranges like synth-P..synth-U, or comma lists.  [default: P..U]",
)
@click.option(
    "--train-maps",
    "train_spec",
    default=None,
    help="Maps whose stores train the wan link-state classifier.  [default: A..O]",
)
@click.option("--seeds", type=int, default=None, help="Seeds (episodes) per target.  [default: 20]")
@click.option(
    "--maps-dir",
    type=click.Path(file_okay=False),
    default=None,
    envvar="WDTGEN_MAPS_DIR",
    show_envvar=True,
    help="Folder of Gibson maps (resolves study labels to their names).",
)
@config_file_option("A TOML file of evaluation settings (e.g. the config.toml of an earlier run).")
@set_option(
    "Override one setting, e.g. --set nav.robot_radius_m=0.12 or "
    "--set planner.global_interval=50 (repeatable)."
)
@click.option("--workers", type=int, default=None, help="Processes evaluating maps in parallel.")
@click.option(
    "--sample",
    is_flag=True,
    default=None,
    help="Learned policies sample their headings instead of taking the most likely one.",
)
@click.option("--max-actions", type=int, default=None, help="Action cap per episode [2000].")
@click.option("--no-noise", is_flag=True, help="Disable actuation and odometry noise.")
@click.option("--progress/--no-progress", default=True, help="Show a progress bar.")
@output_option(
    "dir",
    "Folder for episodes.csv, summary.csv, results.md, config.toml, npl_spl.png and "
    "trajectories_<map>.png.",
    dest="out_dir",
)
def evaluate_cmd(
    policies,
    stores_dir,
    test_field,
    maps_spec,
    train_spec,
    seeds,
    maps_dir,
    config_file,
    sets,
    workers,
    sample,
    max_actions,
    no_noise,
    progress,
    out_dir,
):
    """Evaluate navigation policies: success, NPL (all and successful episodes) and SPL per map
    and target category, mean ± std over seeds.

    Everything is checked before any episode runs (stores intact with their targets, the start
    on free floor, the output folder writable); a bad input exits 2 and writes nothing.

    \b
    Examples:
      wdtgen evaluate --policy oracle --policy heading-oracle --policy wan --policy vslam \\
          --stores stores/ --maps P..U --train-maps A..O --seeds 20 -o results/
      wdtgen evaluate --policy runs/pirl/pirl.pt --stores stores/ -o results/pirl
      wdtgen evaluate --config results/config.toml --set nav.robot_radius_m=0.12 -o results2
    """
    from ..configuration import from_dict, load_toml, parse_overrides, replace_dotted, to_dict
    from ..errors import ConfigError
    from ..study import EvalConfig, evaluate
    from ..study.policies import CLASSIFIER_POLICIES

    base = load_toml(config_file) if config_file else {}
    if not policies and not base.get("policies"):
        raise ConfigError("give at least one --policy (e.g. --policy wan) or a --config file")
    data = {**to_dict(EvalConfig(maps=("x",), test_field=True)), **base}
    if not base:
        data["test_field"], data["maps"] = False, []
    if policies:
        data["policies"] = list(policies)
    if stores_dir is not None:
        data["stores_dir"], data["test_field"] = stores_dir, False
    if test_field:
        data["test_field"], data["stores_dir"] = True, None
    if maps_spec is not None or not data.get("maps"):
        data["maps"] = map_names(maps_spec or "P..U", maps_dir)
    if train_spec is not None or not data.get("train_maps"):
        want_wan = any(p in CLASSIFIER_POLICIES for p in data.get("policies") or [])
        data["train_maps"] = map_names(train_spec or "A..O", maps_dir) if want_wan else []
    for key, value in (("seeds", seeds), ("workers", workers)):
        if value is not None:
            data[key] = value
    if sample:
        data["deterministic"] = False
    if max_actions is not None:
        data["nav"]["max_actions"] = max_actions
    if no_noise:
        data["nav"].update(actuation_noise=False, odometry_noise=False, range_sigma_m=0.0)
    cfg = replace_dotted(from_dict(EvalConfig, data), parse_overrides(sets))
    test_scene = None
    if cfg.test_field:
        from ..testing.navfield import geometric_scene as test_scene
    evaluate(
        cfg,
        out_dir,
        log=lambda s: click.echo(s, err=True),
        progress=progress,
        test_scene=test_scene,
    )
    click.echo(f"wrote {out_dir}/results.md, summary.csv, episodes.csv, config.toml and plots")

"""The study's evaluation protocol: policies x test maps x targets x seeds -> episode rows.

1. check everything before any compute: the output folder is writable, every store exists, is
   intact (checksums) and carries the ``targets`` attributes with a start on free floor where
   the robot can stand, every policy name resolves;
2. train the WAN link-state classifier on the training maps (when ``wan`` is evaluated);
3. per test map: the noise-free oracle's episode of every target gives NPL's denominator (a
   target the oracle cannot reach is reported and skipped); every policy then runs ``seeds``
   episodes per target, the seeds batched in one :class:`~wdtgen.nav.hierarchy.HierarchicalNav`;
   maps run in ``workers`` processes;
4. write ``episodes.csv``, ``summary.csv``, ``results.md``, ``npl_spl.png``,
   ``trajectories_<map>.png`` and ``config.toml`` (each atomically, only after all episodes ran).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np

from ..atomic import atomic_path
from ..configuration import to_toml
from ..errors import ConfigError, OutputError, StoreError
from ..nav.agents import oracle_actions
from ..nav.hierarchy import run_policy_episodes
from ..nav.scene import NAV_VARIABLES, WirelessScene, load_scene, test_field_scene
from ..nav.sim import NavSim
from .config import EvalConfig
from .metrics import episode_row, summarise, write_csv, write_summary_csv
from .plots import plot_bars, plot_trajectories
from .policies import CLASSIFIER_POLICIES, PolicySpec, check_policy_name, policy_spec
from .report import results_markdown


def check_output_dir(out_dir: str | Path, create: bool = False) -> Path:
    """Prove ``out_dir`` writable without writing anything (an existing folder, or a creatable
    one below a writable existing parent); ``create`` then makes it. :class:`OutputError`
    otherwise."""
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise OutputError(f"-o {out}: exists and is not a folder; choose a folder for the results")
    parent = out
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK):
        raise OutputError(f"-o {out}: cannot write into {parent}; choose a writable folder")
    if create:
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OutputError(f"-o {out}: cannot create it ({exc.strerror})") from None
    return out


def load_checked_scene(map_name: str, cfg: EvalConfig, test_scene=None) -> WirelessScene:
    """The scene of one map, checked for the evaluation (module docstring, step 1); with
    ``cfg.test_field``, ``test_scene`` builds it (:func:`wdtgen.nav.scene.test_field_scene`)."""
    if cfg.test_field:
        scene = test_field_scene(test_scene, map_name, cfg.n_targets)
    else:
        path = Path(cfg.stores_dir) / f"{map_name}.zarr"
        if not path.exists():
            raise StoreError(
                f"no store for map {map_name!r} at {path}; build it with `wdtgen build --map "
                f"{map_name} -o {cfg.stores_dir}` or point --stores at the folder holding "
                f"{map_name}.zarr"
            )
        from ..store import require_intact

        require_intact(path, variables=NAV_VARIABLES)
        scene = load_scene(path, name=map_name)
    sim = NavSim(scene, cfg.nav, batch=1, mapping=False)
    if not sim.allowed_at(scene.start_pose[:2]):
        raise StoreError(
            f"{map_name}: the start ({scene.start_pose[0]:.2f}, {scene.start_pose[1]:.2f}) m has "
            f"less than the {sim.required_clearance_m:.3f} m clearance a robot of radius "
            f"{cfg.nav.robot_radius_m} m needs; rebuild the store with `wdtgen build --start X,Y`"
            " or lower nav.robot_radius_m"
        )
    return scene


def evaluate_scene(
    scene: WirelessScene,
    specs: Sequence[PolicySpec],
    seeds: Sequence[int],
    cfg: EvalConfig,
    log: Callable[[str], None] = print,
    tick: Callable[[int], None] = lambda n: None,
) -> tuple[list[dict], dict]:
    """Episode rows of every policy x target x seed on one scene, and the trajectories
    ``{(policy, target, seed): (n, 2)}``."""
    oracle = {r.target: r for r in oracle_actions(scene, cfg.nav, cfg.planner)}
    usable = []
    for t, r in oracle.items():
        if r.success and np.isfinite(r.shortest_m):
            usable.append(t)
        else:
            log(f"{scene.name}: target {t} skipped: the noise-free oracle cannot reach it")
    rows, trajectories = [], {}
    seeds = np.asarray(list(seeds), np.int64)
    for spec in specs:
        nav = cfg.nav
        if "target_detector" in spec.sensors:
            nav = replace(nav, target_detector=True)
        for t in usable:
            if spec.make is None:
                recs = [replace(oracle[t], seed=int(s)) for s in seeds]
            else:
                policies = [spec.make(int(s)) for s in seeds]
                recs = run_policy_episodes(
                    scene, policies, np.full(len(seeds), t), seeds, nav, cfg.planner
                )
            for r in recs:
                rows.append(episode_row(spec.label, spec.kind, r, oracle[t].n_actions))
                if r.seed == int(seeds[0]) and r.trajectory is not None:
                    trajectories[(spec.label, t, r.seed)] = (r.trajectory, r.success)
            tick(len(recs))
    return rows, trajectories


_FORKED: dict = {}


def _map_job(i: int):
    st = _FORKED
    scene = st["scenes"][i]
    rows, traj = evaluate_scene(
        scene, st["specs"], range(st["cfg"].seeds), st["cfg"], log=lambda s: None
    )
    return i, rows, traj


def evaluate(
    cfg: EvalConfig,
    out_dir: str | Path,
    log: Callable[[str], None] = print,
    progress: bool = True,
    test_scene=None,
) -> dict:
    """Run the protocol (module docstring) and write its outputs into ``out_dir``; returns the
    summary. ``test_scene``: the TEST field's scene factory, needed with ``cfg.test_field``."""
    t_start = time.perf_counter()
    for p in cfg.policies:
        check_policy_name(p)
    out = check_output_dir(out_dir)
    if cfg.test_field:
        log("NOTE: --test-field: the geometric TEST field, not ray-traced data")
    scenes = [load_checked_scene(m, cfg, test_scene) for m in cfg.maps]
    needs_train = any(p in CLASSIFIER_POLICIES for p in cfg.policies)
    if needs_train and not cfg.train_maps:
        raise ConfigError("the wan policy needs --train-maps for its link-state classifier")
    train = [load_checked_scene(m, cfg, test_scene) for m in cfg.train_maps] if needs_train else []
    specs, trained = [], {}
    for p in cfg.policies:
        specs.append(
            policy_spec(
                p,
                cfg.planner,
                lambda: train,
                seed=cfg.classifier_seed,
                out_dir=None,
                deterministic=cfg.deterministic,
                nav=cfg.nav,
                trained=trained,
            )
        )
        if "accuracy" in specs[-1].info:
            log(
                f"{specs[-1].name}: link-state classifier hold-out accuracy "
                f"{specs[-1].info['accuracy']:.3f}"
            )
    from tqdm.auto import tqdm

    total = sum(len(cfg.policies) * s.n_tx * cfg.seeds for s in scenes)
    bar = tqdm(total=total, desc="episodes", unit="ep", disable=not progress, leave=False)
    results: list = [None] * len(scenes)
    if cfg.workers > 1 and len(scenes) > 1:
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor, as_completed

        _FORKED.update(scenes=scenes, specs=specs, cfg=cfg)
        ctx = mp.get_context("fork")
        with ProcessPoolExecutor(min(cfg.workers, len(scenes)), mp_context=ctx) as pool:
            futs = [pool.submit(_map_job, i) for i in range(len(scenes))]
            for f in as_completed(futs):
                i, rows, traj = f.result()
                results[i] = (rows, traj)
                bar.update(len(cfg.policies) * scenes[i].n_tx * cfg.seeds)
                log(f"{scenes[i].name}: {len(rows)} episodes")
        _FORKED.clear()
    else:
        for i, scene in enumerate(scenes):
            t0 = time.perf_counter()
            rows, traj = evaluate_scene(scene, specs, range(cfg.seeds), cfg, log, bar.update)
            results[i] = (rows, traj)
            log(f"{scene.name}: {len(rows)} episodes in {time.perf_counter() - t0:.1f} s")
    bar.close()
    check_output_dir(out, create=True)
    rows = [r for rs, _ in results for r in rs]
    summary = summarise(rows)
    wall = time.perf_counter() - t_start
    _write_outputs(out, cfg, specs, scenes, results, rows, summary, wall)
    return summary


def _write_outputs(out, cfg, specs, scenes, results, rows, summary, wall_s) -> None:
    with atomic_path(out / "episodes.csv") as tmp:
        write_csv(rows, tmp)
    with atomic_path(out / "summary.csv") as tmp:
        write_summary_csv(summary, tmp)
    with atomic_path(out / "config.toml") as tmp:
        tmp.write_text(to_toml(cfg, "wdtgen evaluate configuration (every setting of this run)"))
    with atomic_path(out / "results.md") as tmp:
        tmp.write_text(results_markdown(cfg, specs, summary, wall_s))
    with atomic_path(out / "npl_spl.png") as tmp:
        plot_bars(summary, tmp, title=f"{', '.join(cfg.maps)}: {cfg.seeds} seeds per target")
    spec = next((s for s in specs if "model" in s.info), None)
    if spec is not None:  # wan and wan-aoa share one classifier
        with atomic_path(out / "wan_classifier.npz") as tmp:
            spec.info["model"].save(tmp)
    for scene, (_, traj) in zip(scenes, results, strict=True):
        with atomic_path(out / f"trajectories_{scene.name}.png") as tmp:
            plot_trajectories(scene, traj, 0, tmp)

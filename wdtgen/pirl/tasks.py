"""Scenes and tasks of a training run: the scene of a map, the task order of a scene (LOS first),
the deterministic schedule with rotation, the per-episode environment seeds.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import StoreError


def load_scene(
    map_name: str, stores_dir: str | None, test_field: bool, n_tx: int = 10, test_scene=None
):
    """The :class:`~wdtgen.nav.scene.WirelessScene` of a map: from ``stores_dir/<map>.zarr`` (the
    one store loader, :func:`wdtgen.nav.scene.load_scene`) or, with ``test_field``, the
    geometric TEST field (not ray-traced data) that ``test_scene`` builds
    (:func:`wdtgen.nav.scene.test_field_scene`)."""
    if test_field:
        from ..nav.scene import test_field_scene

        return test_field_scene(test_scene, map_name, n_tx)
    from ..nav.scene import load_scene as load_store_scene

    path = Path(stores_dir) / f"{map_name}.zarr"
    if not path.exists():
        raise StoreError(
            f"no store {path}; build it with `wdtgen build --map {map_name}` or pass "
            "--test-field for the geometric test field"
        )
    return load_store_scene(path, name=map_name)


def task_order(scene, limit: int) -> list[tuple[int, int]]:
    """[(tx, category)] of a scene: LOS first, then first-order, then higher-order NLOS targets
    (outage targets last), stable in target index. With ``limit`` below the number of targets,
    ``limit`` of them evenly spaced over that order (so a reduced budget still spans the
    categories)."""
    cats = sorted((scene.category_of(t), t) for t in range(scene.n_tx))
    if limit < len(cats):
        pick = np.unique(np.round(np.linspace(0, len(cats) - 1, limit)).astype(int))
        cats = [cats[i] for i in pick]
    return [(t, c) for c, t in cats]


def build_schedule(
    n_tasks: int, rotation: bool, seed: int, rotation_max: int | None = None
) -> list[tuple[int, str]]:
    """[(task index, phase 'main' | 'rotation')] of the whole run (deterministic in ``seed``).
    After task k, rotation revisits floor((k + 1) / 2) finished tasks (at most
    ``rotation_max`` when given: the study's schedule grows quadratically, 5,775 stages for 150
    tasks)."""
    out: list[tuple[int, str]] = []
    for k in range(n_tasks):
        out.append((k, "main"))
        if rotation and k >= 1:
            rng = np.random.default_rng(np.random.SeedSequence([seed, k, 0x0207]))
            n = (k + 1) // 2 if rotation_max is None else min((k + 1) // 2, int(rotation_max))
            pick = rng.choice(k + 1, size=n, replace=False)
            out += [(int(j), "rotation") for j in pick]
    return out


def episode_seed(seed: int, stage: int, episode: int) -> int:
    """Integer environment seed of one episode (a function of run seed, stage, episode)."""
    return int(np.random.SeedSequence([seed, stage, episode, 0xE915]).generate_state(1)[0])

"""Build configuration: round trips, overrides, TOML, validation messages."""

from __future__ import annotations

import pytest

from wdtgen.errors import ConfigError, InputError
from wdtgen.pipeline.config import BuildConfig, TargetsConfig, load_config_file, to_toml
from wdtgen.pipeline.targets import read_tx_csv


def test_round_trip_dict_and_toml(tmp_path):
    c = BuildConfig().replace(
        {"seed": 7, "trace.max_reflections": 4, "targets.start_xy_m": [1.0, -2.0]}
    )
    assert BuildConfig.from_dict(c.to_dict()) == c
    p = tmp_path / "c.toml"
    p.write_text(to_toml(c).replace("# start_xy_m = (unset)", ""))
    back, extra = load_config_file(p)
    assert back == c and extra == {}


def test_toml_map_key_and_unknown_keys(tmp_path):
    p = tmp_path / "c.toml"
    p.write_text('map = ["demo"]\nseed = 3\n[trace]\nmax_reflections = 2\n')
    c, extra = load_config_file(p)
    assert c.seed == 3 and c.trace.max_reflections == 2 and extra == {"map": ["demo"]}
    p.write_text("[trace]\nmax_reflection = 2\n")
    with pytest.raises(ConfigError, match="max_reflection"):
        load_config_file(p)
    p.write_text("seed = [\n")
    with pytest.raises(ConfigError, match="TOML"):
        load_config_file(p)


@pytest.mark.parametrize(
    "overrides, fragment",
    [
        ({"seed": -1}, "seed"),
        ({"trace.max_reflections": 9}, "max_reflections"),
        ({"targets.mode": "explicit"}, "positions"),
        ({"scene.frequency_hz": 35e9}, "must agree"),
        ({"nope": 1}, "unknown configuration key"),
        ({"store.rx_per_unit": 3}, "store.rx_per_unit must be an integer in 16..65536"),
        ({"store.rx_block": 3}, "store.rx_per_unit"),  # the old name still works
        ({"store.n_path": 0}, "store.n_path"),
    ],
)
def test_invalid_values(overrides, fragment):
    with pytest.raises(ConfigError, match=fragment):
        BuildConfig().replace(overrides)


def test_targets_config():
    t = TargetsConfig(mode="explicit", positions=[[1, 2, 1.5]])
    assert t.positions == ((1.0, 2.0, 1.5),)
    with pytest.raises(ConfigError, match="at least one target"):
        TargetsConfig(n_los=0, n_nlos1=0, n_nlos2=0)


def test_tx_csv(tmp_path, shared_data):
    pos = read_tx_csv(shared_data / "Bowlus_tx_pos.csv")
    assert pos.shape == (10, 3) and pos[0].tolist() == [10.5, -14.65, 1.5]


def test_tx_csv_errors(tmp_path):
    p = tmp_path / "t.csv"
    p.write_text("a,b\n1,2\n")
    with pytest.raises(InputError, match="x, y, z"):
        read_tx_csv(p)
    p.write_text("x,y,z\n1,foo,2\n")
    with pytest.raises(InputError, match="numeric"):
        read_tx_csv(p)


def test_stores_written_before_the_renames_still_load(tmp_path):
    """``wdtgen build --config OLD_STORE``: store.stored_paths / rx_block are read as the
    renamed store.n_path / rx_per_unit, and an old ``layout`` attribute as well."""
    import zarr

    from wdtgen.pipeline.config import StoreConfig
    from wdtgen.store import StoreLayout

    old = BuildConfig().to_dict()
    old["store"] = {"stored_paths": 12, "rx_block": 256}
    zarr.open_group(
        str(tmp_path / "old.zarr"), mode="w", attributes={"config": {"build": old}, "map_name": "m"}
    )
    config, extra = load_config_file(tmp_path / "old.zarr")
    assert config.store == StoreConfig(n_path=12, rx_per_unit=256) and extra == {"map": ["m"]}
    assert "rx_block" not in config.to_dict()["store"]
    layout = StoreLayout(n_tx=1, n_rx=300, floor_shape=(4, 4), nav_shape=(2, 2), rx_per_unit=64)
    legacy = {k: v for k, v in layout.to_dict().items() if k != "rx_per_unit"}
    assert StoreLayout.from_dict({**legacy, "rx_block": 64}) == layout
    assert StoreLayout.from_dict(layout.to_dict()) == layout

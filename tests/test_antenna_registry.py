"""Antenna files: every shipped file loads and validates; registry lookup and error messages."""

from __future__ import annotations

import numpy as np
import pytest

from wdtgen.antenna import antenna_dirs, list_antennas, load_device, load_element
from wdtgen.antenna.registry import ENV_VAR, load_any
from wdtgen.errors import ConfigError, InputError, MalformedFileError

SHIPPED = antenna_dirs()[0]


def test_search_path_is_repo_antennas_folder() -> None:
    assert SHIPPED.name in ("antennas", "_antennas")
    assert (SHIPPED / "rx_3x_ula_1x8.toml").is_file()


def test_every_shipped_file_loads_and_validates() -> None:
    files = sorted(SHIPPED.glob("*.toml"))
    entries = list_antennas()
    assert {e.path for e in entries} >= set(files)
    for e in entries:
        obj = load_any(e)
        assert obj.name == e.name
        assert e.description, f"{e.path} needs a description"
        assert obj.source, f"{e.path} must cite its source"


def test_default_devices_match_the_study() -> None:
    rx, tx = load_device("rx-3x-ula-1x8"), load_device("tx-3x-upa-2x4")
    assert [a.shape for a in rx.arrays] == [(1, 8)] * 3
    assert [a.shape for a in tx.arrays] == [(2, 4)] * 3
    for dev in (rx, tx):
        assert [a.boresight_az_deg for a in dev.arrays] == [0.0, 120.0, -120.0]
        assert all(a.spacing_wl == (0.5, 0.5) for a in dev.arrays)
    assert rx.n_channels == 24
    cb = tx.codebook
    assert cb.n_codewords == 24
    np.testing.assert_allclose(np.sort(np.mod(cb.az_deg, 360)), 15.0 * np.arange(24))
    # each codeword is served by the array with the highest gain toward it
    gains = tx.array_gain(cb.az_deg, cb.el_deg)
    np.testing.assert_allclose(gains[np.arange(24), cb.array_index], gains.max(axis=1))


def _write(tmp_path, name: str, text: str):
    (tmp_path / f"{name}.toml").write_text(text)


def test_user_directory_adds_an_antenna(tmp_path, monkeypatch) -> None:
    _write(
        tmp_path,
        "mine",
        'kind = "device"\nname = "my-ula"\ndescription = "d"\nsource = "s"\n'
        'element = "isotropic"\n[array]\nshape = [1, 4]\nboresights_az_deg = [90.0]\n',
    )
    monkeypatch.setenv(ENV_VAR, str(tmp_path))
    names = [e.name for e in list_antennas()]
    assert "my-ula" in names and "rx-3x-ula-1x8" in names
    dev = load_device("my-ula")
    assert dev.n_channels == 4 and dev.arrays[0].boresight_az_deg == 90.0


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ('kind = "element"\nname = "x"\nmodel = "isotropic"\nhpbw_deg = 3\n', "unknown key"),
        ('kind = "element"\nname = "x"\nmodel = "dipole"\n', "unknown pattern model"),
        ('kind = "antenna"\nname = "x"\n', "kind must be"),
        ('kind = "device"\nname = "x"\nelement = "nope"\n[array]\nshape = [1, 8]\n', "nope"),
        ('kind = "device"\nname = "x"\nelement = "isotropic"\n[array]\nshape = [1]\n', "shape"),
        (
            'kind = "element"\nname = "x"\nmodel = "3gpp-38.901"\nhpbw_vertical_deg = -5.0\n',
            "hpbw_vertical_deg",
        ),
    ],
)
def test_invalid_files_give_clear_config_errors(tmp_path, monkeypatch, text, match) -> None:
    _write(tmp_path, "bad", text)
    monkeypatch.setenv(ENV_VAR, str(tmp_path))
    with pytest.raises(ConfigError, match=match):
        for e in list_antennas():
            load_any(e)


def test_malformed_toml_and_duplicates(tmp_path, monkeypatch) -> None:
    _write(tmp_path, "broken", "kind = = 3")
    monkeypatch.setenv(ENV_VAR, str(tmp_path))
    with pytest.raises(MalformedFileError, match="not valid TOML"):
        list_antennas()
    (tmp_path / "broken.toml").unlink()
    _write(tmp_path, "dup", 'kind = "element"\nname = "isotropic"\nmodel = "isotropic"\n')
    with pytest.raises(ConfigError, match="defined twice"):
        list_antennas()


def test_unknown_name_lists_available() -> None:
    with pytest.raises(InputError, match="rx-3x-ula-1x8"):
        load_device("no-such-device")
    with pytest.raises(ConfigError, match="unknown antenna element"):
        load_element("rx-3x-ula-1x8")


def test_installed_wheel_copy_is_preferred(tmp_path, monkeypatch) -> None:
    from wdtgen.antenna import registry

    pkg = tmp_path / "site" / "wdtgen"
    pkg.mkdir(parents=True)
    monkeypatch.setattr(registry, "__file__", str(pkg / "antenna" / "registry.py"))
    monkeypatch.delenv(ENV_VAR, raising=False)
    assert antenna_dirs() == [tmp_path / "site" / "antennas"]  # source-tree layout
    (pkg / "_antennas").mkdir()
    assert antenna_dirs() == [pkg / "_antennas"]  # wheel: force-included copy

"""``wdtgen antennas list`` (the group is registered in the main CLI by wdtgen.cli)."""

from __future__ import annotations

import json

from click.testing import CliRunner

from wdtgen.cli.antennas import antennas_group


def test_list_shows_every_antenna() -> None:
    res = CliRunner().invoke(antennas_group, ["list", "--json"])
    assert res.exit_code == 0, res.output
    rows = {r["name"]: r for r in json.loads(res.output)}
    assert {"rx-3x-ula-1x8", "tx-3x-upa-2x4", "patch-28ghz-3gpp"} <= set(rows)
    assert "24 codewords" in rows["tx-3x-upa-2x4"]["detail"]
    text = CliRunner().invoke(antennas_group, ["list"])
    assert text.exit_code == 0 and "rx-3x-ula-1x8" in text.output

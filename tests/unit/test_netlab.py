"""The test LAN's hosts are set up as a real LAN's machines are told to be (issue #31): the cap
on TCP's retransmission back-off that `deploy/sysctl/90-sqkf-lan.conf` sets is the one
`sqkf.netlab` gives its hosts, so the partition tests and the chaos benchmark measure the
deployment the docs describe."""

from __future__ import annotations

import re

import pytest

from repo_paths import DEPLOY
from sqkf.netlab import TCP_RTO_MAX_MS, NetLab


def _settings(text: str) -> dict[str, str]:
    """``key = value`` lines of a sysctl.d file (comments and blanks left out)."""
    pairs = (re.fullmatch(r"\s*([\w.]+)\s*=\s*(\S+)\s*", line) for line in text.splitlines()
             if line.strip() and not line.lstrip().startswith(("#", ";")))
    return {m[1]: m[2] for m in pairs if m}


def test_the_deployed_sysctl_caps_tcp_back_off_as_the_test_lan_does() -> None:
    """The deployment file and the lab agree on net.ipv4.tcp_rto_max_ms, nothing else is in the
    file, and the cap is under the 2 s in which a robot is to step again after its link returns."""
    settings = _settings((DEPLOY / "sysctl" / "90-sqkf-lan.conf").read_text())
    assert settings.keys() == {"net.ipv4.tcp_rto_max_ms"}
    assert int(settings["net.ipv4.tcp_rto_max_ms"]) == TCP_RTO_MAX_MS < 2000


@pytest.mark.parametrize("bad", [0, -5, 120_001])
def test_a_back_off_cap_outside_the_kernels_range_is_refused_naming_it(bad: int) -> None:
    """The kernel takes 1..120,000 ms; anything else is named before a namespace is made."""
    with pytest.raises(ValueError, match="rto_max_ms: 1..120000"):
        NetLab(2, rto_max_ms=bad)

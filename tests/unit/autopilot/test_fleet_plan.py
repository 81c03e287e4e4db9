"""Issue 13, pure parts of ``python -m autopilot fleet``: the vehicles' instances share no
MAVLink port, each has its own name and system id, and bad counts are refused (exit 2)."""

from __future__ import annotations

import pytest

from autopilot.__main__ import main
from autopilot.fleet import connect_table, fleet_instances, vehicles


def _ports(v) -> set[int]:
    """Every port a vehicle binds or sends to (``LinkPlan``)."""
    out = {v.tcp_port}
    for u in v.plan.udp:
        out |= {u.peer_port} | ({u.bind_port} if u.bind_port else set())
    return out


@pytest.mark.parametrize("n, first", [(10, 0), (10, 120), (25, 0), (3, 244)])
def test_no_two_vehicles_of_a_fleet_share_a_port_a_name_or_a_system_id(n, first):
    fleet = vehicles(n, first)
    assert len(fleet) == n and fleet[0].instance == first
    assert len({v.name for v in fleet}) == n and len({v.system_id for v in fleet}) == n
    for i, a in enumerate(fleet):
        for b in fleet[i + 1:]:
            assert not (_ports(a) & _ports(b)), (a, b)
    table = connect_table(fleet)
    for v in fleet:
        assert f"tcp:127.0.0.1:{v.tcp_port}" in table and f"--instance {v.instance}" in table


def test_the_instances_are_packed_as_tightly_as_the_port_rule_allows():
    inst = fleet_instances(10)
    assert inst == sorted(inst) and inst[:5] == [0, 2, 4, 6, 8]
    for k in range(inst[-1]):  # every instance skipped would share a port with one taken
        if k not in inst:
            assert any(abs(k - j) in (1, 10, 11, 29, 30, 40) for j in inst if j < k)


@pytest.mark.parametrize("argv", [["fleet", "--vehicles", "0"], ["fleet", "--vehicles", "-3"],
                                  ["fleet", "--vehicles", "100"],
                                  ["fleet", "--vehicles", "3", "--first-instance", "252"]])
def test_a_fleet_that_cannot_be_laid_out_is_a_one_line_error(argv, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("python -m autopilot fleet: error:")

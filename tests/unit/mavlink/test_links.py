import pytest

from autopilot.mavlink.links import LinkPlan


def test_instance_0_uses_the_sitl_ports():
    p = LinkPlan.for_instance(0)
    assert p.system_id == 1 and p.host == "127.0.0.1"
    assert [(u.name, u.bind_port, u.peer_port) for u in p.udp] == [
        ("gcs", 18570, 14550), ("api", 14580, 14540), ("gcs2", 18571, 14551)]
    assert p.tcp_port == 5760


def test_instance_n_shifts_ports_and_never_needs_another_instances_port():
    bound = {}
    for n in range(0, 20):
        p = LinkPlan.for_instance(n)
        assert p.system_id == n + 1 and p.tcp_port == 5760 + 10 * n
        assert p.udp[0].bind_port == 18570 + n and p.udp[1].peer_port == 14540 + n
        for u in p.udp:
            if u.bind_port and not u.bind_optional:
                assert u.bind_port not in bound, (n, u, bound.get(u.bind_port))
                bound[u.bind_port] = n


@pytest.mark.parametrize("n", [-1, 254])
def test_instance_out_of_range_is_refused(n):
    with pytest.raises(ValueError):
        LinkPlan.for_instance(n)


def test_only_the_second_gcs_port_is_a_preference():
    assert [u.bind_optional for u in LinkPlan.for_instance(0).udp] == [False, False, True]
    assert LinkPlan.for_instance(3).udp[2].bind_port == 0


def test_demo_rejects_a_bad_origin_with_exit_2(capsys):
    from autopilot.mavlink.demo import main

    assert main(["--origin", "95,0,0", "--duration-s", "0"]) == 2  # fails before any socket
    assert "invalid origin" in capsys.readouterr().err

"""bridge.web.options and bridge.run.address: --web, --web-controls and --flightgear parsed."""

import argparse

import pytest

from bridge.run.address import parse_host_port
from bridge.web.options import flightgear_address, web_options


def args(**values) -> argparse.Namespace:
    return argparse.Namespace(**{"web": None, "web_controls": False, "signing_key": None,
                                 "flightgear": None, **values})  # fmt: skip


def test_a_bare_port_is_loopback_and_a_host_is_kept():
    assert parse_host_port("8080", "--web") == ("127.0.0.1", 8080)
    assert parse_host_port("0.0.0.0:0", "--web") == ("0.0.0.0", 0)
    assert parse_host_port(":5503", "--flightgear") == ("127.0.0.1", 5503)


@pytest.mark.parametrize("text", ["", "http", "host:", "1:2:x", "70000", "-1"])
def test_a_bad_address_is_refused_naming_the_option(text):
    with pytest.raises(ValueError, match="--web expects"):
        parse_host_port(text, "--web")


def test_controls_need_the_page_and_never_come_with_signing(tmp_path):
    assert web_options(args()) is None
    with pytest.raises(ValueError, match="--web-controls without --web"):
        web_options(args(web_controls=True))
    with pytest.raises(ValueError, match="does not authenticate"):
        web_options(args(web="0", web_controls=True, signing_key=str(tmp_path / "key")))
    options = web_options(args(web="0", web_controls=True))
    assert (options.host, options.port, options.controls) == ("127.0.0.1", 0, True)


def test_a_page_beyond_loopback_is_said(capsys):
    web_options(args(web="0.0.0.0:0"))
    assert "reachable beyond loopback" in capsys.readouterr().err


def test_flightgear_needs_a_port():
    assert flightgear_address(args()) is None
    assert flightgear_address(args(flightgear="5503")) == ("127.0.0.1", 5503)
    with pytest.raises(ValueError, match="not 0"):
        flightgear_address(args(flightgear="0"))


def test_the_command_line_refuses_what_cannot_be_served(tmp_path, capsys):
    from bridge.cli.main import main

    assert main(["fly", "--autopilot", "px4", "--web", "0", "--web-controls"]) == 2
    assert "built-in autopilot only" in capsys.readouterr().err
    key = tmp_path / "key"
    key.write_text("a passphrase")
    args = ["fly", "--no-mavlink", "--web", "0", "--web-controls", "--signing-key", str(key)]
    assert main([*args, "--duration", "1"]) == 2
    assert "does not authenticate" in capsys.readouterr().err
    assert main(["replay", str(tmp_path / "none.tlog"), "--web", "0", "--speed", "max"]) == 2
    assert "not max" in capsys.readouterr().err
    assert main(["fly", "--no-mavlink", "--web", "host:port", "--duration", "1"]) == 2
    assert "--web expects [HOST:]PORT" in capsys.readouterr().err

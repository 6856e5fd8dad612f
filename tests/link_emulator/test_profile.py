"""Link profiles: every shipped profile loads with the figures the issue asks for, and a broken
profile is refused with an error naming the file and the field."""

from pathlib import Path

import pytest
import zenoh

from shared.link_profile import LINKS_DIR, ProfileError, load_profile, profile_names

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = ["local", "iss", "lunar", "lunar-lossy", "mars-near", "mars-far", "disrupted", "outage-burst"]


def test_every_shipped_profile_loads():
    assert set(SHIPPED) <= set(profile_names())
    for name in profile_names():
        profile = load_profile(name)
        assert profile.name == name
        assert profile.description


@pytest.mark.parametrize(
    "name, one_way, loss",
    [
        ("local", 0.0, 0.0),
        ("iss", 0.3, 0.0),
        ("lunar", 1.28, 0.01),
        ("lunar-lossy", 1.28, 0.30),
        ("mars-near", 180.0, 0.0),
        ("mars-far", 1338.0, 0.0),
        ("disrupted", 1.28, 0.30),
    ],
)
def test_shipped_figures(name, one_way, loss):
    profile = load_profile(name)
    for d in (profile.up, profile.down):
        assert d.delay_s == pytest.approx(one_way)
        assert d.nominal_loss == pytest.approx(loss)
    assert profile.rtt_s == pytest.approx(2 * one_way, abs=1e-9)


def test_disrupted_is_bursty_with_two_minute_long_outages():
    profile = load_profile("disrupted")
    assert profile.up.loss.model == "gilbert_elliott"
    assert [o.duration_s for o in profile.up.outages] == [60.0, 60.0]
    assert profile.down.outages == profile.up.outages


def test_outage_burst_is_asymmetric_with_bursty_loss_down_and_a_five_minute_outage():
    profile = load_profile("outage-burst")
    assert (profile.up.delay_s, profile.down.delay_s) == (2.0, 1.28)
    assert profile.down.loss.model == "gilbert_elliott" and profile.down.nominal_loss == pytest.approx(0.4)
    assert profile.up.nominal_loss == 0.0
    assert [o.duration_s for o in profile.down.outages] == [300.0] and profile.up.outages == profile.down.outages
    assert not profile.contact_plan  # unplanned: the ends must find it


def test_contact_plan_parses_to_planned_gaps(tmp_path):
    path = tmp_path / "planned.yaml"
    path.write_text("defaults: {delay_s: 1}\ncontact_plan:\n  - {start_s: 3000, duration_s: 900, every_s: 7200}\n  - {start_s: 600, duration_s: 300}\n")
    plan = load_profile(path).contact_plan
    assert [(g.start_s, g.duration_s, g.every_s) for g in plan.gaps] == [(600.0, 300.0, None), (3000.0, 900.0, 7200.0)]
    assert plan.gap_end(700.0) == 900.0 and plan.gap_end(3000.0 + 7200.0 + 1) == 3000.0 + 7200.0 + 900.0
    assert plan.gap_end(900.0) is None


def test_a_64_kb_downlink_fits_every_capped_profile():
    for name in profile_names():
        down = load_profile(name).down
        if down.bandwidth_bps:
            assert down.queue_bytes >= 4 * 65536
            assert 65536 * 8 / down.bandwidth_bps < 5.0


def test_load_by_path_and_defaults_merge(tmp_path):
    path = tmp_path / "mine.yaml"
    path.write_text(
        "defaults: {delay_s: 2.0, loss: 0.1}\n"
        "down: {delay_s: 3.0, loss: {model: independent, p: 0.2}}\n"
    )
    profile = load_profile(path)
    assert profile.name == "mine"
    assert (profile.up.delay_s, profile.up.nominal_loss) == (2.0, 0.1)
    assert (profile.down.delay_s, profile.down.nominal_loss) == (3.0, 0.2)
    assert profile.rtt_s == 5.0
    assert load_profile(str(path)).up == profile.up


def test_gilbert_elliott_nominal_loss_from_stationary_distribution(tmp_path):
    path = tmp_path / "ge.yaml"
    path.write_text(
        "defaults:\n  delay_s: 1.0\n  loss: {model: gilbert_elliott, p_good_to_bad: 0.1, p_bad_to_good: 0.3,"
        " loss_in_good: 0.02, loss_in_bad: 0.8}\n"
    )
    # stationary bad share 0.1 / 0.4 = 0.25 -> 0.75 * 0.02 + 0.25 * 0.8
    assert load_profile(path).up.nominal_loss == pytest.approx(0.215)


@pytest.mark.parametrize(
    "text, field",
    [
        ("defaults: {delay_s: -1}", "defaults.delay_s"),
        ("up: {delay_s: fast}", "up.delay_s"),
        ("defaults: {loss: 1.5}", "defaults.loss"),
        ("down: {loss: {model: independent, p: -0.1}}", "down.loss.p"),
        ("up: {loss: {model: burst}}", "up.loss.model"),
        ("up: {loss: {model: gilbert_elliott, p_good_to_bad: 0.1}}", "up.loss.p_bad_to_good"),
        ("defaults: {jitter: {distribution: cauchy, scale: 1}}", "defaults.jitter.distribution"),
        ("defaults: {jitter: {distribution: normal}}", "defaults.jitter.scale"),
        ("defaults: {duplicate_p: 2}", "defaults.duplicate_p"),
        ("down: {reorder_p: .nan}", "down.reorder_p"),
        ("up: {bandwidth_bps: 0}", "up.bandwidth_bps"),
        ("up: {queue_bytes: 1.5}", "up.queue_bytes"),
        ("defaults: {outages: [{start_s: 10}]}", "defaults.outages[0].duration_s"),
        ("defaults: {outages: [{start_s: 10, duration_s: 0}]}", "defaults.outages[0].duration_s"),
        ("defaults: {outages: {start_s: 1}}", "defaults.outages"),
        ("outages_from: command", "outages_from"),
        ("defaults: {delay_s: 1}\ncontact_plan: {start_s: 1, duration_s: 5}", "contact_plan"),
        ("defaults: {delay_s: 1}\ncontact_plan: [{start_s: 10}]", "contact_plan[0].duration_s"),
        ("defaults: {delay_s: 1}\ncontact_plan: [{start_s: 0, duration_s: 5}, {start_s: -1, duration_s: 5}]", "contact_plan[1].start_s"),
        ("defaults: {delay_s: 1}\ncontact_plan: [{start_s: 10, duration_s: 0}]", "contact_plan[0].duration_s"),
        ("defaults: {delay_s: 1}\ncontact_plan: [{start_s: 10, duration_s: 60, every_s: 60}]", "contact_plan[0].every_s"),
        ("defaults: {delay_s: 1}\ncontact_plan: [{start_s: 10, duration_s: 6, every_s: .inf}]", "contact_plan[0].every_s"),
        ("defaults: {delay_s: 1}\ncontact_plan: [{start_s: 10, duration_s: 6, end_s: 16}]", "contact_plan[0].end_s"),
        ("defaults: {delay_s: 1}\ncontact_plan: [7]", "contact_plan[0]"),
        ("defaults: {delai_s: 1}", "defaults.delai_s"),
        ("sideways: {}", "sideways"),
        ("up: [1, 2]", "up"),
        ("", "(top level)"),
        ("description: a link with no delay given", "up.delay_s"),
        ("up: {delay_s: 1.0}", "down.delay_s"),
    ],
)
def test_broken_profile_names_file_and_field(tmp_path, text, field):
    path = tmp_path / "broken.yaml"
    path.write_text(text + "\n")
    with pytest.raises(ProfileError) as err:
        load_profile(path)
    assert err.value.where == field
    assert str(path) in str(err.value) and field in str(err.value)


def test_unknown_name_and_bad_yaml(tmp_path):
    with pytest.raises(ProfileError, match="no profile named 'venus'"):
        load_profile("venus")
    bad = tmp_path / "bad.yaml"
    bad.write_text("defaults: {delay_s: [1,\n")
    with pytest.raises(ProfileError, match="not valid YAML"):
        load_profile(bad)
    with pytest.raises(ProfileError, match="cannot read"):
        load_profile(tmp_path / "missing.yaml")


def test_zenoh_configs_are_tls_routers_with_explicit_endpoints_and_no_scouting():
    for name, port in (("ground", 7447), ("flight", 7448)):
        config = zenoh.Config.from_file(str(ROOT / "ops" / "zenoh" / f"{name}.json5"))
        assert config.get_json("mode") == '"router"'
        assert config.get_json("listen/endpoints") == f'["tls/127.0.0.1:{port}"]'
        assert config.get_json("scouting/multicast/enabled") == "false"
        assert config.get_json("scouting/gossip/enabled") == "false"
        assert config.get_json("scouting/delay") == "0"
    assert LINKS_DIR == ROOT / "ops" / "links"


def test_the_emulator_refuses_missing_certificates_naming_the_file(tmp_path):
    from typer.testing import CliRunner

    from link_emulator.__main__ import app

    result = CliRunner().invoke(app, ["--profile", "local", "--ground-connect", "tls/127.0.0.1:1",
                                      "--flight-connect", "tls/127.0.0.1:2", "--tls", str(tmp_path / "none"),
                                      "--log-dir", str(tmp_path / "logs")])
    assert result.exit_code == 2 and isinstance(result.exception, SystemExit)
    assert f"{tmp_path / 'none' / 'ca.pem'}: file: missing: make the certificates with `ground keys tls`" in result.output
    assert not (tmp_path / "logs").exists()  # nothing started

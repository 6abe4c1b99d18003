//! `controller.leader_switch` in the simulator: off by default, applied to the agent that
//! leads, validated with the field named.

use sim::engine::Simulator;
use sim::Scenario;
use std::path::Path;

fn testbed5_text() -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/testbed5.yaml");
    std::fs::read_to_string(path).expect("config/testbed5.yaml")
}

fn with_switch(rule: &str) -> Result<Scenario, sim::ConfigError> {
    // testbed5 flies the one controller (no `controller:` section): add the rule alone.
    let text = format!("{}controller:\n  leader_switch: {rule}\n", testbed5_text());
    Scenario::from_yaml(&text, Path::new("switch.yaml"))
}

#[test]
fn only_the_front_agent_yields_and_only_after_its_time() {
    let sc = with_switch("{after_s: 5.0}").expect("valid");
    let mut sim = Simulator::new(&sc);
    // The V stands by 4 s; its front agent leads (E ≈ 0) from about then.
    for _ in 0..450 {
        sim.step_control_only().expect("step");
    }
    assert!(
        sim.agents.iter().all(|a| a.switch.yields == 0),
        "none before 5 s"
    );
    for _ in 450..1000 {
        sim.step_control_only().expect("step");
    }
    let yielded: Vec<&str> = sim
        .agents
        .iter()
        .filter(|a| a.switch.yields > 0)
        .map(|a| a.id.as_str())
        .collect();
    assert_eq!(yielded, vec!["a2"], "the centre agent leads testbed5's V");
    let lead = sim.agents.iter().find(|a| a.id == "a2").expect("a2");
    assert!(
        lead.state.v < 0.8 * 0.42 + 0.01,
        "it flies the yield speed: {}",
        lead.state.v
    );
}

#[test]
fn leader_switch_out_of_range_names_its_field() {
    for (rule, field) in [
        ("{after_s: -1.0}", "controller.leader_switch.after_s"),
        (
            "{after_s: 5.0, yield_speed: 1.5}",
            "controller.leader_switch.yield_speed",
        ),
        (
            "{after_s: 5.0, lead_below: 0.6, seated_above: 0.5}",
            "controller.leader_switch.seated_above",
        ),
        ("{after_s: 5.0, after: 3}", "controller.leader_switch"),
        (
            "{after_s: 5.0, peel_off: {side_m: 0.2}}",
            "controller.leader_switch.peel_off.side_m",
        ),
        (
            "{after_s: 5.0, peel_off: {out_spead: 2.0}}",
            "controller.leader_switch",
        ),
    ] {
        let e = with_switch(rule).expect_err(rule).to_string();
        assert!(
            e.contains(field) && e.contains("switch.yaml"),
            "{rule}: {e}"
        );
    }
}

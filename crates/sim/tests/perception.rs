//! Noisy, delayed perception of the others (scenario `perception`): off by default, seeded,
//! validated.

use sim::engine::Simulator;
use sim::Scenario;
use std::path::Path;

fn testbed5(extra: &str) -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/testbed5.yaml");
    let text = std::fs::read_to_string(&path).expect("config/testbed5.yaml") + extra;
    Scenario::from_yaml(&text, Path::new("testbed5+perception.yaml")).expect("valid")
}

fn fly(sc: &Scenario, steps: usize) -> Vec<[u64; 4]> {
    let mut sim = Simulator::new(sc);
    for _ in 0..steps {
        sim.step().expect("step");
    }
    sim.agents
        .iter()
        .map(|a| {
            [
                a.state.pos.x.to_bits(),
                a.state.pos.y.to_bits(),
                a.state.theta.to_bits(),
                a.state.v.to_bits(),
            ]
        })
        .collect()
}

#[test]
fn exact_perception_flies_the_same_flock_as_no_perception_bit_for_bit() {
    let plain = fly(&testbed5(""), 300);
    let zero = "perception: {position_noise_m: 0.0, delay_s: 0.0}\n";
    assert_eq!(plain, fly(&testbed5(zero), 300));
}

#[test]
fn noisy_perception_repeats_with_its_seed_and_changes_the_flight() {
    let noisy = "perception: {position_noise_m: 0.005}\n";
    let a = fly(&testbed5(noisy), 300);
    assert_eq!(a, fly(&testbed5(noisy), 300));
    assert_ne!(a, fly(&testbed5(""), 300));
    let late = "perception: {delay_s: 0.1}\n";
    assert_ne!(fly(&testbed5(late), 300), fly(&testbed5(""), 300));
}

#[test]
fn perception_out_of_range_names_the_field() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/testbed5.yaml");
    let text = std::fs::read_to_string(&path).expect("config/testbed5.yaml");
    for (extra, field) in [
        (
            "perception: {position_noise_m: -0.1}\n",
            "perception.position_noise_m",
        ),
        ("perception: {delay_s: .nan}\n", "perception.delay_s"),
        ("perception: {delay_s: 30.0}\n", "perception.delay_s"),
        ("perception: {lag_s: 0.1}\n", "perception"),
    ] {
        let e = Scenario::from_yaml(&(text.clone() + extra), Path::new("p.yaml"))
            .expect_err(extra)
            .to_string();
        assert!(e.contains(field) && e.contains("p.yaml"), "{extra}: {e}");
    }
}

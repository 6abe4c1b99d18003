use super::*;
use std::path::Path;

/// The agents after `steps` of [`Simulator::step`] and of [`Simulator::step_control_only`].
fn run_both(config: &str, steps: usize) -> (Vec<SimAgent>, Vec<SimAgent>) {
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../config")
            .join(config),
    )
    .expect("config file")
    .replace("solver: clarabel", "solver: active_set");
    let sc = Scenario::from_yaml(&text, Path::new(config)).expect("valid");
    let (mut full, mut lean) = (Simulator::new(&sc), Simulator::new(&sc));
    for _ in 0..steps {
        full.step().expect("full step");
        lean.step_control_only().expect("control-only step");
    }
    (full.agents, lean.agents)
}

#[test]
fn skipping_the_moment_at_kappa_zero_flies_the_same_flock() {
    let (full, lean) = run_both("flock11.yaml", 500);
    for (f, l) in full.iter().zip(&lean) {
        // W takes another closed form (one logarithm): equal up to rounding.
        assert!(
            (f.state.pos - l.state.pos).norm() < 1e-9,
            "{} moved apart",
            f.id
        );
        let (fo, lo) = (f.last.expect("stepped"), l.last.expect("stepped"));
        assert!((fo.w - lo.w).abs() <= 1e-9 * (1.0 + fo.w.abs()));
        assert_eq!(fo.mode, lo.mode);
        assert!(
            fo.m.is_finite() && lo.m.is_nan(),
            "M is reported as not evaluated"
        );
    }
}

/// Bits of every agent's state and last step output.
fn bits(agents: &[SimAgent]) -> Vec<[u64; 6]> {
    agents
        .iter()
        .map(|a| {
            let o = a.last.expect("stepped");
            [
                a.state.pos.x.to_bits(),
                a.state.pos.y.to_bits(),
                a.state.theta.to_bits(),
                a.state.v.to_bits(),
                o.w.to_bits(),
                o.e.to_bits(),
            ]
        })
        .collect()
}

#[test]
fn planning_on_worker_threads_flies_the_same_flock_bit_for_bit() {
    // flock11 as shipped: Clarabel, whose solvers are per thread.
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/flock11.yaml"),
    )
    .expect("config/flock11.yaml");
    let sc = Scenario::from_yaml(&text, Path::new("flock11")).expect("valid");
    let steps = |threads: usize| {
        std::thread::scope(|s| {
            let mut sim = Simulator::new(&sc);
            if threads > 1 {
                sim.spawn_workers(s, threads - 1);
            }
            for k in 0..300 {
                if k % 5 == 0 {
                    sim.step().expect("step");
                } else {
                    sim.step_control_only().expect("step");
                }
            }
            (bits(&sim.agents), sim.min_separation.to_bits())
        })
    };
    let one = steps(1);
    assert_eq!(one, steps(2));
    assert_eq!(one, steps(4));
    // More workers than agents: the extra ones idle, the answer is the same.
    assert_eq!(one, steps(13));
}

#[test]
fn agents_with_a_rolling_moment_cost_always_get_it() {
    let (full, lean) = run_both("pair.yaml", 300);
    for (f, l) in full.iter().zip(&lean) {
        assert_eq!(f.state.pos, l.state.pos, "{}", f.id);
        assert_eq!(f.last.map(|o| o.m), l.last.map(|o| o.m));
    }
}

#[test]
fn spatial_grid_finds_every_wake_the_exhaustive_search_finds() {
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/flock11.yaml"),
    )
    .expect("config/flock11.yaml")
    .replace("count: 11", "count: 40")
    .replace("solver: clarabel", "solver: active_set")
    .replace("spacing_m: 0.5", "spacing_m: 0.3");
    let sc = Scenario::from_yaml(&text, Path::new("grid-test")).expect("valid");
    let mut grid = Simulator::new(&sc);
    grid.brute_force_max = 0;
    let mut brute = Simulator::new(&sc);
    brute.brute_force_max = usize::MAX;
    for _ in 0..300 {
        grid.step().expect("grid step");
        brute.step().expect("brute step");
    }
    let mut helped = 0;
    for (g, b) in grid.agents.iter().zip(&brute.agents) {
        // Same wakes, summed in another order: equal up to rounding.
        assert!(
            (g.state.pos - b.state.pos).norm() < 1e-9,
            "{} moved apart",
            g.id
        );
        let (gw, bw) = (g.last.map(|o| o.w), b.last.map(|o| o.w));
        let (gw, bw) = (gw.unwrap_or(f64::NAN), bw.unwrap_or(f64::NAN));
        assert!(
            (gw - bw).abs() <= 1e-9 * (1.0 + bw.abs()),
            "{}: W {gw} vs {bw}",
            g.id
        );
        if bw > 0.0 {
            helped += 1;
        }
    }
    assert!(
        helped > 30,
        "the test fleet must actually interact ({helped})"
    );
    assert!((grid.min_separation - brute.min_separation).abs() < 1e-12);
}

#[test]
fn the_separation_sweep_finds_the_same_nearest_pair_as_every_pair() {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    for round in 0..60 {
        let n = rng.gen_range(0..200);
        let off = Vector2::new(rng.gen_range(-1e3..1e3), rng.gen_range(-1e3..1e3));
        // Lines either way, grids with exact ties (and duplicates), clouds.
        let mut pts: Vec<Vector2<f64>> = (0..n)
            .map(|j| match round % 4 {
                0 => off + Vector2::new(0.0, 0.5 * j as f64),
                1 => off + Vector2::new(0.3 * j as f64, 1e-3 * rng.gen::<f64>()),
                2 => off + Vector2::new((j % 5) as f64 * 0.5, (j / 5 % 7) as f64 * 0.5),
                _ => off + Vector2::new(rng.gen_range(-9.0..9.0), rng.gen_range(-3.0..3.0)),
            })
            .collect();
        let mut every = f64::INFINITY;
        for (k, a) in pts.iter().enumerate() {
            for b in &pts[k + 1..] {
                every = every.min((a - b).norm_squared());
            }
        }
        assert_eq!(
            snapshot::min_sep2(&mut pts).to_bits(),
            every.to_bits(),
            "round {round}, n = {n}"
        );
    }
}

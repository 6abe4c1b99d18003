//! The future-work studies' headline figures, on a few seeds (the report runs them all).

use paper::studies::{disturbances, StudyContext};
use std::path::PathBuf;

fn ctx(name: &str) -> StudyContext {
    let out = std::env::temp_dir().join(format!("paper-studies-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&out).expect("temp dir");
    StudyContext {
        out,
        jobs: 2,
        config_dir: repo_files::config_dir(),
    }
}

fn png(path: PathBuf) {
    let bytes = std::fs::read(&path).expect("figure written");
    assert_eq!(bytes[..8], plots::PNG_SIGNATURE, "{}", path.display());
}

#[test]
fn losing_the_front_agent_costs_the_flock_more_than_losing_its_chain_end() {
    let c = ctx("disturbances");
    let d = disturbances::measure(&c, &[1, 2]).expect("study runs");
    assert_eq!(d.v_at_event, vec![1, 2], "testbed5 is a V at the event");
    let of = |ev| d.events.iter().filter(move |e| e.event == ev);
    for e in of(disturbances::Event::RemoveFront) {
        // The new front agent loses its upwash for good and the flock re-forms behind it.
        let rec = e.recovery_s.expect("the formation comes back");
        assert!(rec > 1.0, "seed {}: the V broke and took {rec} s", e.seed);
        assert!(
            e.energy_lost_pct > 5.0,
            "seed {}: {}",
            e.seed,
            e.energy_lost_pct
        );
    }
    for e in of(disturbances::Event::RemoveEnd) {
        // Nobody flew in the rearmost agent's wake.
        assert_eq!(e.recovery_s, Some(0.0), "seed {}", e.seed);
        assert!(
            e.energy_lost_pct.abs() < 1.0,
            "seed {}: {}",
            e.seed,
            e.energy_lost_pct
        );
    }
    for e in of(disturbances::Event::Join) {
        let s = e.joiner_saving_pct.expect("a join reports its saving");
        assert!(s > 5.0, "seed {}: the joiner takes a seat ({s} %)", e.seed);
    }
    // Exact perception first. Under the one controller 20 mm of noise keeps the V in every
    // seed and costs a little of the savings (under a point); 10 ms of delay costs nothing.
    let p = &d.perception;
    let exact = &p[0];
    let noisy = p.iter().find(|r| r.noise_m == 0.02).expect("σ = 20 mm");
    let late = p.iter().find(|r| r.delay_s == 0.01).expect("τ = 10 ms");
    assert_eq!(exact.v_runs, 2);
    assert_eq!(noisy.v_runs, 2, "{noisy:?}");
    let cost = exact.mean_saving_pct - noisy.mean_saving_pct;
    assert!((0.3..1.5).contains(&cost), "{noisy:?} vs {exact:?}");
    assert_eq!(late.v_runs, 2);
    assert!((late.mean_saving_pct - exact.mean_saving_pct).abs() < 0.5);
    let s = disturbances::section(&c, &d).expect("section");
    assert!(s
        .claims
        .iter()
        .all(|c| c.verdict == paper::Verdict::Measured));
    png(c.out.join(disturbances::FIGURE));
}

#[test]
fn slowest_in_front_helps_every_agent_of_a_c1_spread_but_not_every_seat_of_the_homogeneous_flock() {
    use paper::studies::heterogeneity::{self, Spread};
    let c = ctx("heterogeneity");
    let h = heterogeneity::measure(&c).expect("study runs");
    let (slow, fast) = (
        h.of(Spread::C1, true).expect("C1 slowest first"),
        h.of(Spread::C1, false).expect("C1 fastest first"),
    );
    // The flock flies at its front agent's v*: 0.9x and 1.1x the homogeneous 0.42 m/s.
    assert!(
        (slow.front_speed - 0.378).abs() < 0.01,
        "{}",
        slow.front_speed
    );
    assert!(
        (fast.front_speed - 0.462).abs() < 0.01,
        "{}",
        fast.front_speed
    );
    // Agent k (k-th slowest) sits at seat k in one flock and at seat 4 − k in the other.
    for k in 0..5 {
        assert!(
            slow.saving_pct[k] > fast.saving_pct[4 - k],
            "agent {k}: {} vs {}",
            slow.saving_pct[k],
            fast.saving_pct[4 - k]
        );
    }
    // Against the homogeneous flock the fastest agents, in the outer seats, lose: the
    // paper's "every agent gains" does not hold seat by seat here.
    for s in Spread::ALL {
        assert!(h.seats_gaining(s).expect("measured") < 4, "{s:?}");
    }
    let sec = heterogeneity::section(&c, &h).expect("section");
    assert!(sec
        .claims
        .iter()
        .any(|c| c.id == "study.heterogeneity.c1.vs_reversed"
            && c.verdict == paper::Verdict::Reproduced));
    png(c.out.join(heterogeneity::FIGURE));
}

#[test]
fn theorem_two_equilibrium_ends_at_kappa_star_and_a_flat_wake_gives_no_v() {
    use paper::studies::feasibility;
    let c = ctx("feasibility");
    let path = c.config_dir.join("studies").join(feasibility::FILE);
    let sc = sim::Scenario::load(&path).expect("valid file");
    let p = sc.file.params;
    // κ = 0: the follower's seat just outside √2 b, near 2b (Theorem 2).
    let (y, e) = feasibility::equilibrium(&p)
        .expect("valid")
        .expect("exists at κ = 0");
    assert!((1.42..2.3).contains(&y) && e < 0.0, "y*/b = {y}, E = {e}");
    let ks = feasibility::kappa_star(&p).expect("valid");
    assert!((3.5..4.5).contains(&ks), "κ* = {ks} 1/m");
    let at = |kappa: f64| {
        let q = model::config::ParamsConfig { kappa, ..p };
        feasibility::equilibrium(&q).expect("valid")
    };
    assert!(at(0.95 * ks).is_some() && at(1.05 * ks).is_none());
    // The simulated V: testbed5's own cell forms in every seed; a wake as long as its
    // distance (μ/σ = 0.75) in none.
    assert_eq!(feasibility::formed_in(&c, &[], &[1, 2]).expect("runs"), 2);
    let long = [("params.sigma".to_string(), format!("{}", p.mu / 0.75))];
    assert_eq!(feasibility::formed_in(&c, &long, &[1, 2]).expect("runs"), 0);
}

#[test]
fn a_leader_that_slows_to_yield_drags_its_followers_down_instead_of_handing_over_the_front() {
    use paper::studies::leader_switch;
    let c = ctx("leader_switch");
    let rules = [leader_switch::Rule::Off, leader_switch::Rule::Slow];
    let f = leader_switch::measure_rules(&c, &[1], Some(120.0), &rules, &[]).expect("study runs");
    let (off, on) = (&f[0], &f[1]);
    assert_eq!(
        (off.rule, on.rule),
        (leader_switch::Rule::Off, leader_switch::Rule::Slow)
    );
    // The isolated v* is 0.42 m/s: without the rule the flock flies it, with the rule the
    // leader's yields (0.8 v*₀) hold the whole flock back.
    assert!((off.mean_speed - 0.42).abs() < 0.01, "{}", off.mean_speed);
    assert!(on.mean_speed < 0.41, "{}", on.mean_speed);
    // The same agent stays in front, and the energy of the agents is no more even.
    assert_eq!(on.front_changes, off.front_changes);
    assert!(on.saving_spread_pp() > off.saving_spread_pp() - 2.0);
    assert!(on.mean_saving_pct() < off.mean_saving_pct());
    leader_switch::section(&c, &f, &[]).expect("section");
    png(c.out.join(leader_switch::FIGURE));
}

/// The separation minimum of the leader-switch file's controller, m.
fn separation_min(c: &StudyContext) -> f64 {
    let path = c
        .config_dir
        .join("studies")
        .join(paper::studies::leader_switch::FILE);
    let sc = sim::Scenario::load(&path).expect("valid file");
    sc.controller.separation.expect("the one controller").min_m
}

#[test]
fn a_leader_that_peels_off_hands_over_the_front_and_the_v_re_forms_behind_the_next() {
    use leader_switch::Rule;
    use paper::studies::leader_switch;
    let c = ctx("leader_switch_peel");
    // Five minutes: the file's rule yields after 120 s at the front, so twice.
    let rules = [Rule::Off, Rule::PeelOff];
    let f = leader_switch::measure_rules(&c, &[1], Some(300.0), &rules, &[]).expect("study runs");
    let (off, on) = (&f[0], &f[1]);
    assert_eq!((off.rule, on.rule), (Rule::Off, Rule::PeelOff));
    assert_eq!(off.front_changes, 0, "without the rule one agent leads");
    assert!(on.front_changes >= 2, "front changes: {}", on.front_changes);
    // The V stands most of the time, re-forms within a minute and stands at the end; nobody
    // comes closer than the controller's separation minimum.
    assert!(on.formation_share > 0.8, "{}", on.formation_share);
    assert!(on.longest_break_s < 60.0, "{}", on.longest_break_s);
    assert_eq!(on.final_shape, sim::Shape::V);
    let min = separation_min(&c);
    assert!(
        on.min_separation_m >= min,
        "{} < {min}",
        on.min_separation_m
    );
    // The benefit is shared: the largest and smallest ∫E dt come within a few times of each
    // other, from a hundredfold without the rule.
    assert!(
        off.cost_ratio() > 50.0 && on.cost_ratio() < 5.0,
        "{} {}",
        off.cost_ratio(),
        on.cost_ratio()
    );
    assert!(on.least_saving_pct() > off.least_saving_pct() + 1.0);
    assert!(
        on.saving_spread_pp() < off.saving_spread_pp() - 2.0,
        "{} vs {}",
        on.saving_spread_pp(),
        off.saving_spread_pp()
    );
}

#[test]
fn under_seat_seeking_a_fast_step_out_and_drop_back_keep_the_leaver_in_front() {
    use leader_switch::Rule;
    use paper::studies::leader_switch;
    let c = ctx("leader_switch_fast");
    // The former controller's peel-off (out at 1.5 v*₀, back at 0.8 v*₀): the followers seek
    // their seats behind the leaver and slow with it, so the front never changes hands.
    let fast: Vec<(String, String)> = [("yield_speed", "0.8"), ("peel_off.out_speed", "1.5")]
        .iter()
        .map(|(k, v)| (format!("controller.leader_switch.{k}"), v.to_string()))
        .collect();
    let f = leader_switch::measure_rules(&c, &[1], Some(300.0), &[Rule::PeelOff], &fast)
        .expect("study runs");
    assert_eq!(f[0].front_changes, 0, "{:?}", f[0]);
    assert!(f[0].mean_speed < 0.41, "{}", f[0].mean_speed);
}

#[test]
fn the_same_peel_off_setting_hands_over_the_front_of_twenty_one_agents() {
    use leader_switch::Rule;
    use paper::studies::leader_switch;
    let c = ctx("leader_switch_21");
    // The file's 10 minutes: the hand-overs reach enough of the 21 to lift the least saving.
    let rules = [Rule::Off, Rule::PeelOff];
    let f = leader_switch::measure_rules(&c, &[1], None, &rules, &leader_switch::sized(21))
        .expect("study runs");
    let (off, on) = (&f[0], &f[1]);
    assert_eq!(on.saving_pct.len(), 21);
    assert_eq!(off.front_changes, 0, "without the rule one agent leads");
    assert!(on.front_changes >= 2, "front changes: {}", on.front_changes);
    assert_eq!(on.final_shape, sim::Shape::V);
    assert!(on.formation_share > 0.6, "{}", on.formation_share);
    let min = separation_min(&c);
    assert!(
        on.min_separation_m >= min,
        "{} < {min}",
        on.min_separation_m
    );
    assert!(on.least_saving_pct() > off.least_saving_pct() + 1.0);
    assert!(
        on.saving_spread_pp() < off.saving_spread_pp() - 2.0,
        "{} vs {}",
        on.saving_spread_pp(),
        off.saving_spread_pp()
    );
}

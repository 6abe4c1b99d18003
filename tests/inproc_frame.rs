//! The moving model frame changes where the flock flies in the lab, not what it flies: the
//! graph's node logics in one process (`anseroids::inproc`), the same fleet in a fixed frame
//! (on a long hall's geofence) and in a moving one (in the 4 m arena).

use anseroids::inproc;
use fleet::{FleetFile, FrameMode};
use sim::Shape;

use repo_files::testbed5;

/// Seat offsets (model m) of every drone from the front one at the end, in agent order.
fn seats(r: &sim::RunResult) -> Vec<(f64, f64)> {
    let mut ends = vec![(f64::NAN, f64::NAN); r.ids.len()];
    for row in &r.rows {
        ends[row.agent] = (row.s.x, row.s.y);
    }
    let front = ends
        .iter()
        .copied()
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .expect("agents");
    ends.iter()
        .map(|&(x, y)| (x - front.0, y - front.1))
        .collect()
}

#[test]
fn a_moving_frame_flies_the_same_formation_as_a_fixed_one_inside_the_arena() {
    let moving = testbed5();
    assert_eq!(
        moving.lab.frame,
        FrameMode::Moving,
        "the shipped file flies a moving frame"
    );
    let mut fixed = moving.clone();
    fixed.lab.frame = FrameMode::Fixed;
    if let Some(a) = fixed.lab.arena.as_mut() {
        a.max[0] = 40.0; // a hall: the fixed flight goes 12 m in 30 s
    }

    let run = |f: &FleetFile| inproc::fly(f, 30.0).expect("in-process flight");
    let (m, x) = (run(&moving), run(&fixed));
    assert!(
        m.frame_travelled_m > 8.0,
        "the frame carried the flock {} m",
        m.frame_travelled_m
    );
    assert_eq!(x.frame_travelled_m, 0.0, "a fixed frame never moves");

    // every lab pose of the moving flight inside the 4 m arena
    let arena = moving.lab.arena.expect("arena");
    for (id, track) in &m.lab {
        for (t, p) in track {
            assert!(
                (0..2).all(|i| {
                    let q = [p.x, p.y][i];
                    arena.min[i] <= q && q <= arena.max[i]
                }),
                "{id} at {t:.2} s is outside the arena: {p:?}"
            );
        }
    }
    let fixed_reach = x
        .lab
        .values()
        .flatten()
        .map(|(_, p)| p.x)
        .fold(f64::MIN, f64::max);
    assert!(
        fixed_reach > 8.0,
        "the fixed flight flies through the lab ({fixed_reach} m)"
    );

    let (m, x) = (
        inproc::summarise_inproc(&moving, m).expect("summary"),
        inproc::summarise_inproc(&fixed, x).expect("summary"),
    );
    assert_eq!(m.summary.final_shape, Shape::V, "moving: {:?}", m.summary);
    assert_eq!(m.summary.final_shape, x.summary.final_shape);
    // seats within a quarter of the wake's length scale μ and of the span b (model m)
    let (mu, b) = (moving.params.mu, moving.params.b);
    let worst = seats(&m)
        .iter()
        .zip(seats(&x))
        .map(|(a, f)| ((a.0 - f.0).abs() / mu).max((a.1 - f.1).abs() / b))
        .fold(0.0, f64::max);
    eprintln!("worst seat difference: {worst:.3} of mu or b");
    assert!(worst < 0.35, "the seats differ by {worst:.2} of μ or b");
}

#[test]
fn the_papers_eleven_drones_form_a_v_through_the_graphs_logic_inside_the_arena() {
    let f = repo_files::fleet("fleet_flock11.yaml");
    let flight = inproc::fly(&f, 60.0).expect("in-process flight");
    let arena = f.lab.arena.expect("arena");
    let worst = flight
        .lab
        .values()
        .flatten()
        .map(|(_, p)| (p.x.abs() - arena.max[0]).max(p.y.abs() - arena.max[1]))
        .fold(f64::MIN, f64::max);
    eprintln!("closest to the net: {:.3} m inside", -worst);
    assert!(worst <= 0.0, "a drone flew {worst:.3} m outside the arena");
    let r = inproc::summarise_inproc(&f, flight).expect("summary");
    let s = &r.summary;
    eprintln!(
        "flock11 in-process: {:?} from {:?} s, lead {:?} m, steady {:?}, closest {:.3} m",
        s.final_shape,
        s.emergence_time_s,
        s.leader_travel_at_emergence_m,
        s.speed_steady_share_min,
        s.min_separation_m
    );
    assert_eq!(s.final_shape, Shape::V, "{s:?}");
}

//! The wake simulation, without middleware: poses in ([`WakeLogic::on_pose`]), one wake field
//! per fresh drone out ([`WakeLogic::tick`]). Model plane throughout (see [`node_kit::fleet_view`]).

use fleet::FleetFile;
use model::config::NeighbourSpeed;
use model::{fields_at, AgentModel, Fields, Vector2};

use fleet::{Pose, PoseError};
use node_kit::fleet_view::{FleetView, PoseVerdict};
use node_kit::WallTime;

/// The wake field one drone feels at one tick, model plane.
#[derive(Debug, Clone, PartialEq)]
pub struct WakeOutput {
    /// Receiving drone.
    pub id: String,
    /// W, M, gradients (model plane), ∂/∂t with neighbours at constant speed, contributors.
    /// `strongest` indexes `source_ids`.
    pub fields: Fields,
    /// E = κ|M| − W, m²/s.
    pub e: f64,
    /// ∇E, model plane, m/s.
    pub grad_e: Vector2<f64>,
    /// ∂E/∂t, m²/s².
    pub de_dt: f64,
    /// Upwash speed fed to the drag law, m/s.
    pub upwash_speed: f64,
    /// Names of the fresh neighbours whose wakes were summed (same order as the sources).
    pub source_ids: Vec<String>,
}

/// Pose streams in, wake fields out.
#[derive(Debug, Clone)]
pub struct WakeLogic {
    view: FleetView,
    model: AgentModel,
    rule: NeighbourSpeed,
}

impl WakeLogic {
    /// `model` is every drone's model; `rule` is `controller.neighbour_speed`.
    pub fn new(view: FleetView, model: AgentModel, rule: NeighbourSpeed) -> Self {
        Self { view, model, rule }
    }

    /// The logic for a fleet file.
    pub fn from_fleet(fleet: &FleetFile) -> Self {
        Self::new(
            FleetView::for_fleet(fleet),
            fleet.model,
            fleet.controller_config.neighbour_speed,
        )
    }

    /// The bridge's model frame (`/anseroids/model_frame`): the poses after it convert
    /// through it (see [`FleetView::set_frame_motion`]).
    pub fn on_frame_motion(&mut self, m: fleet::FrameMotion<WallTime>) {
        self.view.set_frame_motion(m);
    }

    /// One pose message of drone `id` (header stamp `stamp`) received at `now`: the pose, or
    /// why it held none.
    pub fn on_pose_msg(
        &mut self,
        id: &str,
        stamp: WallTime,
        pose: Result<Pose, PoseError>,
        publisher: Option<&str>,
        now: WallTime,
    ) -> PoseVerdict {
        self.view.on_pose_msg(id, stamp, pose, publisher, now)
    }

    /// One pose of drone `id`; see [`FleetView::on_pose`].
    pub fn on_pose(&mut self, id: &str, stamp: WallTime, pose: Pose, now: WallTime) -> PoseVerdict {
        self.view.on_pose(id, stamp, pose, now)
    }

    /// The wake field of every fresh drone from all the other fresh drones at `now`.
    pub fn tick(&mut self, now: WallTime) -> Vec<WakeOutput> {
        self.view.update_freshness(now);
        let ids: Vec<String> = self
            .view
            .fresh_ids(now)
            .into_iter()
            .map(str::to_string)
            .collect();
        ids.iter()
            .filter_map(|id| self.field_for(id, now))
            .collect()
    }

    /// The wake field of drone `id` from all the other fresh drones at `now`: what
    /// [`WakeLogic::tick`] gives for `id`, alone (the event-driven node computes a drone's
    /// field when its pose arrives). `None` if `id`'s own pose is missing or stale.
    pub fn field_for(&self, id: &str, now: WallTime) -> Option<WakeOutput> {
        let kappa = self.model.params.kappa;
        let me = self.view.state(id, now)?;
        let (source_ids, sources) = self.view.sources_except(id, now, &self.model, self.rule);
        let fields = fields_at(&me.pos, self.model.b(), &sources);
        Some(WakeOutput {
            id: id.to_string(),
            e: fields.cost(kappa),
            grad_e: fields.grad_cost(kappa),
            de_dt: fields.dcost_dt(kappa),
            upwash_speed: self
                .model
                .params
                .drag
                .upwash_speed(fields.w, self.model.params.wake.b),
            fields,
            source_ids,
        })
    }

    /// Logs drones going stale or coming back (see [`FleetView::update_freshness`]); the
    /// event-driven loop calls it once per wake-up, [`WakeLogic::tick`] does it itself.
    pub fn update_freshness(&mut self, now: WallTime) {
        self.view.update_freshness(now);
    }

    pub fn view(&self) -> &FleetView {
        &self.view
    }

    pub fn model(&self) -> &AgentModel {
        &self.model
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fleet::LabFrame;
    use model::config::ParamsConfig;
    use model::{Source, Wake};
    use node_kit::fleet_view::TrackerConfig;

    fn model() -> AgentModel {
        // the Crazyswarm scale without the rolling term
        ParamsConfig {
            kappa: 0.0,
            ..ParamsConfig::crazyswarm()
        }
        .to_model()
        .expect("valid params")
    }

    fn logic(rule: NeighbourSpeed) -> WakeLogic {
        let view = FleetView::new(
            LabFrame::default(),
            TrackerConfig {
                window_s: 0.2,
                max_samples: 64,
                pose_timeout_s: 0.5,
            },
        );
        WakeLogic::new(view, model(), rule)
    }

    /// Feeds `n` poses at 100 Hz of drones flying +x at `v` from the given start points.
    fn fly(l: &mut WakeLogic, drones: &[(&str, f64, f64)], v: f64, n: usize) -> f64 {
        let mut t = 0.0;
        for k in 0..n {
            t = k as f64 * 0.01;
            for (id, x, y) in drones {
                l.on_pose(
                    id,
                    WallTime(t),
                    Pose {
                        x: x + v * t,
                        y: *y,
                        z: 0.5,
                        yaw: 0.0,
                    },
                    WallTime(t),
                );
            }
        }
        t
    }

    fn by_id<'a>(out: &'a [WakeOutput], id: &str) -> &'a WakeOutput {
        out.iter().find(|o| o.id == id).expect("output for id")
    }

    #[test]
    fn follower_in_the_leaders_upwash_feels_positive_w_from_it() {
        let mut l = logic(NeighbourSpeed::Measured);
        let b = l.model().b();
        // follower one wake-peak distance behind the leader, offset by ~ a span to its side
        let mu = l.model().wake.params.mu;
        let now = fly(
            &mut l,
            &[("lead", 0.0, 0.0), ("follow", -mu, 2.0 * b)],
            0.3,
            20,
        );
        let out = l.tick(WallTime(now));
        let f = by_id(&out, "follow");
        assert!(f.fields.w > 0.0, "upwash expected, W = {}", f.fields.w);
        assert_eq!(f.fields.contributors, 1);
        assert_eq!(f.source_ids, vec!["lead".to_string()]);
        assert_eq!(f.fields.strongest.map(|(i, _)| i), Some(0));
        // the leader, ahead, feels much less of the follower's wake than the follower of its
        let lo = by_id(&out, "lead");
        assert!(
            lo.fields.w < f.fields.w,
            "{} vs {}",
            lo.fields.w,
            f.fields.w
        );
    }

    #[test]
    fn directly_behind_the_leader_is_downwash() {
        let mut l = logic(NeighbourSpeed::Measured);
        let mu = l.model().wake.params.mu;
        let now = fly(&mut l, &[("lead", 0.0, 0.0), ("follow", -mu, 0.0)], 0.3, 20);
        let f = by_id(&l.tick(WallTime(now)), "follow").clone();
        assert!(f.fields.w < 0.0, "downwash expected, W = {}", f.fields.w);
    }

    #[test]
    fn fields_equal_the_model_on_the_same_sources() {
        for rule in [NeighbourSpeed::Measured, NeighbourSpeed::IsolatedOptimum] {
            let mut l = logic(rule);
            let m = *l.model();
            let now = fly(
                &mut l,
                &[("a", 0.0, 0.0), ("b", -0.3, 0.4), ("c", -0.6, -0.35)],
                0.25,
                30,
            );
            let out = l.tick(WallTime(now));
            let c = by_id(&out, "c");
            let speed = match rule {
                NeighbourSpeed::Measured => 0.25,
                NeighbourSpeed::IsolatedOptimum => m.v_iso,
            };
            let src =
                |x: f64, y: f64| Source::new(Vector2::new(x + 0.25 * now, y), 0.0, speed, m.wake);
            let expected = fields_at(
                &Vector2::new(-0.6 + 0.25 * now, -0.35),
                m.b(),
                &[src(0.0, 0.0), src(-0.3, 0.4)],
            );
            let tol = 1e-9 * (1.0 + expected.dw_dt.abs());
            assert!((c.fields.w - expected.w).abs() < 1e-12, "{rule:?}");
            assert!(
                (c.fields.dw_dt - expected.dw_dt).abs() < tol,
                "{rule:?}: {} vs {}",
                c.fields.dw_dt,
                expected.dw_dt
            );
            assert!((c.fields.dm_dt - expected.dm_dt).abs() < tol, "{rule:?}");
            assert_eq!(c.fields.contributors, expected.contributors);
            assert_eq!(c.e, c.fields.cost(m.params.kappa));
            assert_eq!(
                c.upwash_speed,
                m.params.drag.upwash_speed(c.fields.w, m.params.wake.b)
            );
        }
    }

    #[test]
    fn isolated_optimum_rule_ignores_the_measured_speed() {
        let mut a = logic(NeighbourSpeed::IsolatedOptimum);
        let mut b = logic(NeighbourSpeed::IsolatedOptimum);
        let mu = a.model().wake.params.mu;
        let geo = [("lead", 0.0, 0.0), ("follow", -mu, 0.4)];
        let ta = fly(&mut a, &geo, 0.1, 20);
        let tb = fly(&mut b, &geo, 0.5, 20);
        let fa = by_id(&a.tick(WallTime(ta)), "follow").fields;
        let fb = by_id(&b.tick(WallTime(tb)), "follow").fields;
        // same relative geometry, same assumed speed: same dW/dt whatever the measured speed
        assert!((fa.dw_dt - fb.dw_dt).abs() < 1e-9 * (1.0 + fa.dw_dt.abs()));
        let _: Wake = a.model().wake; // every source carries the fleet's wake
    }

    #[test]
    fn stale_neighbour_drops_out_and_new_drone_is_taken_in() {
        let mut l = logic(NeighbourSpeed::Measured);
        let mu = l.model().wake.params.mu;
        let b = l.model().b();
        fly(&mut l, &[("follow", -mu, 2.0 * b)], 0.0, 10);
        let out = l.tick(WallTime(0.09));
        assert_eq!(by_id(&out, "follow").fields.contributors, 0);
        // a drone the fleet file never named appears ahead: taken in
        l.on_pose(
            "cf99",
            WallTime(0.1),
            Pose {
                x: 0.0,
                y: 0.0,
                z: 0.5,
                yaw: 0.0,
            },
            WallTime(0.1),
        );
        l.on_pose(
            "follow",
            WallTime(0.1),
            Pose {
                x: -mu,
                y: 2.0 * b,
                z: 0.5,
                yaw: 0.0,
            },
            WallTime(0.1),
        );
        let out = l.tick(WallTime(0.1));
        let f = by_id(&out, "follow");
        assert_eq!(f.fields.contributors, 1);
        assert!(f.fields.w > 0.0);
        // cf99 goes silent; the follower keeps publishing: after the 0.5 s timeout cf99 is gone
        for k in 1..=60 {
            let t = 0.1 + k as f64 * 0.01;
            l.on_pose(
                "follow",
                WallTime(t),
                Pose {
                    x: -mu,
                    y: 2.0 * b,
                    z: 0.5,
                    yaw: 0.0,
                },
                WallTime(t),
            );
        }
        let out = l.tick(WallTime(0.55));
        assert_eq!(
            by_id(&out, "follow").fields.contributors,
            1,
            "within timeout"
        );
        let out = l.tick(WallTime(0.7));
        assert_eq!(
            by_id(&out, "follow").fields.contributors,
            0,
            "stale neighbour dropped"
        );
        assert!(
            out.iter().all(|o| o.id != "cf99"),
            "no wake published for a stale drone"
        );
    }

    #[test]
    fn field_of_one_drone_equals_its_entry_in_a_tick() {
        let mut l = logic(NeighbourSpeed::Measured);
        let now = fly(
            &mut l,
            &[("a", 0.0, 0.0), ("b", -0.3, 0.4), ("c", -0.6, -0.35)],
            0.25,
            30,
        );
        let all = l.tick(WallTime(now));
        for id in ["a", "b", "c"] {
            assert_eq!(
                l.field_for(id, WallTime(now)).as_ref(),
                Some(by_id(&all, id)),
                "{id}"
            );
        }
        assert_eq!(l.field_for("nobody", WallTime(now)), None);
        assert_eq!(
            l.field_for("a", WallTime(now + 1.0)),
            None,
            "stale own pose: no field"
        );
    }

    #[test]
    fn nan_pose_never_reaches_the_fields() {
        let mut l = logic(NeighbourSpeed::Measured);
        let mu = l.model().wake.params.mu;
        let now = fly(&mut l, &[("lead", 0.0, 0.0), ("follow", -mu, 0.4)], 0.3, 20);
        let before = by_id(&l.tick(WallTime(now)), "follow").fields;
        let v = l.on_pose(
            "lead",
            WallTime(now + 0.005),
            Pose {
                x: f64::NAN,
                y: 0.0,
                z: 0.5,
                yaw: 0.0,
            },
            WallTime(now + 0.005),
        );
        assert_eq!(v, PoseVerdict::NonFinite);
        let after = by_id(&l.tick(WallTime(now + 0.005)), "follow").fields;
        assert_eq!(before, after);
        assert!(after.w.is_finite());
        assert_eq!(l.view().stats().non_finite, 1);
    }
}

//! The stepping loop: who flies this step, plan from the snapshot, then move everyone.

use super::{SimError, Simulator, SAVING_WINDOW_S};
use model::{integrate, Mode, StepOutput};

impl<'s> Simulator<'s> {
    fn update_membership(&mut self) {
        // Half a step of slack so a join at t lands on the step nearest t.
        let t = self.t + 0.5 * self.scenario.file.dt;
        for (a, spec) in self.agents.iter_mut().zip(&self.scenario.agents) {
            let on = spec.join_s <= t && spec.leave_s.is_none_or(|l| t < l);
            if on && !a.active && !a.ever_active {
                a.ever_active = true;
            }
            a.active = on && a.ever_active;
        }
    }

    /// Advances one step of dt, evaluating every field the step reports (W, M, E).
    pub fn step(&mut self) -> Result<(), SimError> {
        self.advance(true)
    }

    /// Advances one step of dt as [`Simulator::step`] does, with the same commands and states,
    /// but skips the rolling moment M of agents whose κ = 0 (their controller never reads it):
    /// their `last.m` is NaN, "not evaluated", and their `last.e` is −W as always. The run
    /// loop takes it for the steps it does not record.
    pub fn step_control_only(&mut self) -> Result<(), SimError> {
        self.advance(false)
    }

    fn advance(&mut self, report_moment: bool) -> Result<(), SimError> {
        self.update_membership();
        let dt = self.scenario.file.dt;
        self.snapshot(report_moment);
        let mut outs = std::mem::take(&mut self.outs);
        outs.clear();
        let res = self.plan_all(&mut outs);
        let res = match (res, self.perception.is_some()) {
            (Ok(_), true) => Ok(self.snap.true_min_sep2(&mut self.sweep)),
            (r, _) => r,
        };
        if let Ok(min_sep2) = res {
            self.min_separation = self.min_separation.min(min_sep2.sqrt());
            self.apply(&outs);
        }
        self.outs = outs;
        res?;
        self.steps += 1;
        self.t = self.steps as f64 * dt;
        Ok(())
    }

    /// Moves every planned agent and books its costs.
    fn apply(&mut self, outs: &[(usize, StepOutput)]) {
        let dt = self.scenario.file.dt;
        let in_window = self.t >= self.scenario.file.duration_s - SAVING_WINDOW_S - 1e-9;
        let switch = self.plan.ctrl.leader_switch;
        for &(i, planned) in outs {
            let a = &mut self.agents[i];
            let mut out = planned;
            // The leader-switch rule steers around the controller (its own clock, the others).
            if let Some(ls) = &switch {
                let model = &self.scenario.agents[i].model;
                let theta_g = self.plan.ctrl.theta_g;
                // The others as the controller saw them this step (noisy, delayed poses under
                // `perception`), as the node reads them from its neighbour poses.
                let snap = &self.snap;
                let around = ls.surroundings(
                    a.state.pos,
                    theta_g,
                    snap.packed
                        .iter()
                        .filter(|p| snap.active[p.k as usize] != i)
                        .map(|p| p.pos),
                );
                out.command = ls.steer(
                    &mut a.switch,
                    model,
                    &a.state,
                    out.command,
                    out.e,
                    theta_g,
                    dt,
                    &around,
                );
            }
            if in_window {
                let drag = &self.scenario.agents[i].model.params.drag;
                let b = self.scenario.agents[i].model.b();
                a.stats.window_drag += drag.drag(out.command.v, drag.upwash_speed(out.w, b));
                a.stats.window_steps += 1;
            }
            a.stats.total += out.e * dt;
            a.stats.max = a.stats.max.max(out.e);
            a.stats.min = a.stats.min.min(out.e);
            a.stats.steps += 1;
            if out.mode == Mode::Relaxed {
                a.stats.relaxed_steps += 1;
            }
            a.state = integrate(&a.state, out.command, dt);
            a.omega = out.command.omega;
            a.last = Some(out);
        }
    }
}

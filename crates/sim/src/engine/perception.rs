//! What the agents see of each other under the scenario's `perception`: noisy, delayed poses.

use super::SimAgent;
use model::{AgentState, Vector2};

/// Noisy, delayed poses of every agent as the others see them (scenario `perception`).
pub(super) struct Perceived {
    /// Delay in whole steps.
    pub(super) delay_steps: usize,
    /// Position noise per coordinate, m (standard deviation).
    pub(super) noise_m: f64,
    pub(super) rng: rand_chacha::ChaCha8Rng,
    /// Each agent's last `delay_steps + 1` states while it is active, oldest first.
    pub(super) history: Vec<std::collections::VecDeque<AgentState>>,
    /// Each agent's pose as broadcast this step.
    pub(super) seen: Vec<AgentState>,
}

impl Perceived {
    /// Keeps the noise apart from the line's jitter, which the same seed drives.
    pub(super) const STREAM: u64 = 0x7065_7263_6570_7421;

    pub(super) fn new(p: &crate::scenario::Perception, dt: f64, seed: u64, n: usize) -> Self {
        use rand::SeedableRng;
        Self {
            delay_steps: (p.delay_s / dt).round() as usize,
            noise_m: p.position_noise_m,
            rng: rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ Self::STREAM),
            history: vec![std::collections::VecDeque::new(); n],
            seen: Vec::with_capacity(n),
        }
    }

    /// One standard normal draw (Box–Muller; two uniforms per draw keep the stream simple).
    pub(super) fn gauss(&mut self) -> f64 {
        use rand::Rng;
        let u1: f64 = 1.0 - self.rng.gen::<f64>(); // (0, 1]: ln is finite
        let u2: f64 = self.rng.gen();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }

    /// This step's broadcast poses, from the agents' states now (in agent order).
    pub(super) fn update(&mut self, agents: &[SimAgent]) {
        self.seen.clear();
        for (i, a) in agents.iter().enumerate() {
            let h = &mut self.history[i];
            if !a.active {
                h.clear();
                self.seen.push(a.state);
                continue;
            }
            h.push_back(a.state);
            while h.len() > self.delay_steps + 1 {
                h.pop_front();
            }
            let mut s = h.front().copied().unwrap_or(a.state);
            if self.noise_m > 0.0 {
                let (dx, dy) = (self.gauss(), self.gauss());
                s.pos += Vector2::new(dx, dy) * self.noise_m;
            }
            self.seen.push(s);
        }
    }
}

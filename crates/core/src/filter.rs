//! A position tracker: the CTRA EKF of component A fed through the measurement deriver,
//! with initialisation, gap re-initialisation and restarts (SPEC §4–§5).
//!
//! One tracker may have several input channels, each with its own deriver, updating the
//! same state: `fusion-direct` feeds UWB and VO into one tracker (SPEC §8).

use crate::config::Config;
use crate::derive::Deriver;
use crate::ekf::{Ctra, Noise, State, IPSI, IX, IY};
use crate::types::{p2, P2};

/// Why the tracker (re-)initialised.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Init {
    /// First sample.
    First,
    /// The input was silent longer than the gap threshold.
    Gap,
    /// The update failed numerically; restarted at the measurement.
    Numerical,
    /// Restarted at a stop estimate (SPEC §4, §7.2).
    Stop,
}

impl Init {
    /// The reason written in events.
    pub fn reason(self) -> &'static str {
        match self {
            Init::First => "first sample",
            Init::Gap => "input gap",
            Init::Numerical => "numerical failure",
            Init::Stop => "stop",
        }
    }
}

/// The CTRA tracker of SPEC §4 with `N` measurement channels.
#[derive(Clone, Debug)]
pub struct Tracker<const N: usize> {
    ekf: Option<Ctra>,
    derivers: [Deriver; N],
    cfg_model: crate::config::MotionModel,
    noise: Noise,
    gap_s: f64,
}

impl<const N: usize> Tracker<N> {
    /// A tracker that initialises on its first sample.
    pub fn new(cfg: &Config) -> Self {
        Self {
            ekf: None,
            derivers: std::array::from_fn(|_| Deriver::new(cfg.derive.clone())),
            cfg_model: cfg.ekf.model,
            noise: Noise::from_config(&cfg.ekf),
            gap_s: cfg.ekf.gap_s,
        }
    }

    /// Feeds the position `p` (mm) at `t` (s) on channel `ch`; returns the initialisation
    /// reason when the filter (re-)started on this sample.
    pub fn push(&mut self, ch: usize, t: f64, p: P2) -> Option<Init> {
        let gap = self.ekf.as_ref().map(|f| t - f.t_s > self.gap_s);
        let mut init = match gap {
            None => Some(Init::First),
            Some(true) => Some(Init::Gap),
            Some(false) => None,
        };
        if init.is_some() {
            self.derivers.iter_mut().for_each(Deriver::clear);
        }
        let m = self.derivers[ch].push(t, p.x, p.y);
        if let Some(f) = self.ekf.as_mut().filter(|_| init.is_none()) {
            f.predict(t);
            if f.update(&m.u, &m.mask).is_err() {
                init = Some(Init::Numerical);
            }
        }
        if init.is_some() {
            let s = State::new(p.x, p.y, 0.0, m.psi().unwrap_or(0.0), 0.0, 0.0);
            let mut f = Ctra::new(s, t, self.cfg_model, self.noise);
            // P0 is diagonal and R positive, so this update cannot fail; if it ever did,
            // the state simply stays at the measurement.
            let _ = f.update(&m.u, &m.mask);
            self.ekf = Some(f);
        }
        init
    }

    /// Restarts at `p` (SPEC §4: `s = (p, 0, ψ, 0, 0)`, `P = P0`), keeping time and course.
    pub fn restart(&mut self, p: P2) {
        if let Some(f) = self.ekf.as_mut() {
            let psi = f.s[IPSI];
            f.reset(State::new(p.x, p.y, 0.0, psi, 0.0, 0.0));
        }
    }

    /// The posterior position, once initialised.
    pub fn position(&self) -> Option<P2> {
        self.ekf.as_ref().map(|f| p2(f.s[IX], f.s[IY]))
    }

    /// The position predicted to `t` (horizon clamped to [0, 0.2] s, SPEC §4).
    pub fn position_at(&self, t: f64) -> Option<P2> {
        self.ekf.as_ref().map(|f| {
            let [x, y] = f.position_at(t);
            p2(x, y)
        })
    }

    /// Mean of the x and y posterior variances (mm²).
    pub fn position_var(&self) -> Option<f64> {
        self.ekf
            .as_ref()
            .map(|f| 0.5 * (f.p[(IX, IX)] + f.p[(IY, IY)]))
    }

    /// Time of the last sample.
    pub fn t_s(&self) -> Option<f64> {
        self.ekf.as_ref().map(|f| f.t_s)
    }

    /// The filter, once initialised.
    pub fn ekf(&self) -> Option<&Ctra> {
        self.ekf.as_ref()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    #[test]
    fn filtered_hover_beats_raw_noise() {
        let cfg = Config::default();
        let mut tr = Tracker::<1>::new(&cfg);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let n = Normal::new(0.0, 70.0).expect("sd");
        let (mut raw, mut filt, mut cnt) = (0.0, 0.0, 0.0);
        for k in 0..400 {
            let t = k as f64 / 27.0;
            let p = p2(1000.0 + n.sample(&mut rng), 500.0 + n.sample(&mut rng));
            tr.push(0, t, p);
            if k > 100 {
                let e = tr.position().expect("init") - p2(1000.0, 500.0);
                raw += (p - p2(1000.0, 500.0)).norm();
                filt += e.norm();
                cnt += 1.0;
            }
        }
        assert!(
            filt / cnt < 0.4 * raw / cnt,
            "filtered {} raw {}",
            filt / cnt,
            raw / cnt
        );
    }

    #[test]
    fn gap_reinitialises() {
        let cfg = Config::default();
        let mut tr = Tracker::<1>::new(&cfg);
        assert_eq!(tr.push(0, 0.0, p2(0.0, 0.0)), Some(Init::First));
        assert_eq!(tr.push(0, 0.5, p2(0.0, 0.0)), None);
        assert_eq!(tr.push(0, 2.0, p2(900.0, 0.0)), Some(Init::Gap));
        let p = tr.position().expect("init");
        assert!((p.x - 900.0).abs() < 1.0, "{p}");
    }
}

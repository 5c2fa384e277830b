//! Component B of the paper: Algorithm 1, the density-based stream clustering that
//! estimates each stopping point from filtered UWB (SPEC §6).
//!
//! One *instance* runs per stop. Filtered UWB posteriors within γ of the stop are inserted
//! into `L`; each insertion counts the neighbours within α (both ways); a point with at
//! least K1 neighbours joins the candidates `C`; a count reaching K2 ends the instance.
//! Because K2 is rarely reached at 27 Hz, SPEC §6 adds termination by departure, absence,
//! arrival at the next stop and end of data. The estimate is the densest point, a real
//! filtered sample (ties to the earliest inserted).
//!
//! Neighbour counting uses a uniform grid hash with cell α (3×3 cells searched), so an
//! insertion costs the size of its neighbourhood, not of `L`.

use std::collections::{HashMap, VecDeque};

use crate::config::DetectorConfig;
use crate::types::{StopSource, P2};

/// The §6 VO speed: displacement between the first and last raw VO samples of the last
/// `window` seconds over their time span, defined once the span reaches `min_span`.
/// Frame-free: it uses raw VO positions.
#[derive(Clone, Debug)]
pub struct VoSpeed {
    window_s: f64,
    min_span_s: f64,
    buf: VecDeque<(f64, P2)>,
    /// The newest sample that left the window: it widens a window that holds too short
    /// a span because the VO is sparse (below ~7.5 Hz no two samples of 0.2 s span
    /// 0.15 s, and the speed would never be defined).
    before: Option<(f64, P2)>,
    /// Whether `before` may widen the window (`time.rate_adaptive`).
    adaptive: bool,
}

impl VoSpeed {
    /// A speed estimator with the detector's window; `adaptive` as `time.rate_adaptive`.
    pub fn new(cfg: &DetectorConfig, adaptive: bool) -> Self {
        Self {
            window_s: cfg.vo_speed_window_s,
            min_span_s: cfg.vo_speed_min_span_s,
            buf: VecDeque::new(),
            before: None,
            adaptive,
        }
    }

    /// Adds a raw VO sample and returns the speed (mm/s), if defined.
    pub fn push(&mut self, t: f64, p_vo: P2) -> Option<f64> {
        while self
            .buf
            .front()
            .is_some_and(|&(tf, _)| tf < t - self.window_s - 1e-9)
        {
            self.before = self.buf.pop_front();
        }
        if self.buf.len() >= crate::derive::MAX_WINDOW {
            self.before = self.buf.pop_front();
        }
        self.buf.push_back((t, p_vo));
        self.speed()
    }

    /// The current speed (mm/s), if defined: SPEC §6's displacement over the window
    /// once its samples span `min_span_s`. When they span less only because the VO is
    /// sparser than the window, the sample just before the window starts the span
    /// instead, provided it is no further than `window_s` from the window's first sample
    /// (a longer gap in the data is not bridged, and at SPEC's 200 Hz nothing changes).
    pub fn speed(&self) -> Option<f64> {
        let (&(t0, p0), &(t1, p1)) = (self.buf.front()?, self.buf.back()?);
        let span = t1 - t0;
        if span >= self.min_span_s {
            return Some((p1 - p0).norm() / span);
        }
        let (tb, pb) = self
            .before
            .filter(|&(tb, _)| self.adaptive && t0 - tb <= self.window_s)?;
        let span = t1 - tb;
        (span >= self.min_span_s).then(|| (p1 - pb).norm() / span)
    }

    /// Forgets the history (a new VO session: positions jump).
    pub fn clear(&mut self) {
        self.buf.clear();
        self.before = None;
    }
}

/// What one sample shows the detector.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Obs {
    /// A UWB sample: the filtered posterior y_u, inserted into L when within γ.
    Uwb {
        /// Timestamp (s).
        t: f64,
        /// Filtered UWB posterior (mm).
        y_u: P2,
    },
    /// A VO sample: the world-frame y_o (if aligned), y_u predicted to its time, and the
    /// VO speed.
    Vo {
        /// Timestamp (s).
        t: f64,
        /// Corrected VO position in the world (mm), when aligned.
        y_o: Option<P2>,
        /// Filtered UWB predicted to `t` (mm).
        y_u: Option<P2>,
        /// The §6 VO speed (mm/s).
        speed: Option<f64>,
    },
}

impl Obs {
    fn t(&self) -> f64 {
        match *self {
            Obs::Uwb { t, .. } | Obs::Vo { t, .. } => t,
        }
    }
    fn y_u(&self) -> Option<P2> {
        match *self {
            Obs::Uwb { y_u, .. } => Some(y_u),
            Obs::Vo { y_u, .. } => y_u,
        }
    }
    fn y_o(&self) -> Option<P2> {
        match *self {
            Obs::Uwb { .. } => None,
            Obs::Vo { y_o, .. } => y_o,
        }
    }
    fn within(&self, s: P2, r: f64) -> bool {
        let near = |p: Option<P2>| p.is_some_and(|p| near(p, s, r));
        near(self.y_u()) || near(self.y_o())
    }
}

/// Whether `p` lies within `r` of `s`: the distance test of SPEC §6, without the square
/// root it does not need (it runs at every sample, for every stop a skip may reach).
#[inline]
fn near(p: P2, s: P2, r: f64) -> bool {
    (p - s).norm_squared() <= r * r
}

/// Why an instance ended (SPEC §6).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EndReason {
    /// Some count reached K2.
    K2,
    /// |L| reached its cap.
    Cap,
    /// The VO showed a hover and then a departure.
    Departure,
    /// Nothing within γ for the absence time.
    Absent,
    /// y_u came within γ of the next stop.
    NextStop,
    /// End of data.
    EndOfData,
}

impl EndReason {
    /// What happened, as the end of "its instance ended when …".
    pub fn describe(self) -> &'static str {
        match self {
            EndReason::K2 => "a count reached K2",
            EndReason::Cap => "its points reached the cap",
            EndReason::Departure => "the VO hovered and then departed",
            EndReason::Absent => "nothing came within γ for the absence time",
            EndReason::NextStop => "the filtered UWB came within γ of the next stop",
            EndReason::EndOfData => "the data ended",
        }
    }
}

/// The outcome of one instance.
#[derive(Clone, Debug, PartialEq)]
pub struct InstanceEnd {
    /// 0-based plan index.
    pub stop: usize,
    /// When the instance started (s).
    pub t_start: f64,
    /// When it ended (s).
    pub t_end: f64,
    /// s'_i from Algorithm 1, if L was not empty.
    pub estimate: Option<P2>,
    /// `Cluster` (K2 or cap) or `Density`.
    pub source: StopSource,
    /// |L|.
    pub n_points: usize,
    /// Whether K2 (or the cap) ended it.
    pub k2_reached: bool,
    /// Why it ended.
    pub reason: EndReason,
    /// Whether the candidates C were non-empty.
    pub had_candidates: bool,
}

/// What a step of the detector did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Step {
    /// An instance that ended at this sample (boxed: it is rare, and a small `Step` is
    /// cheap to make and return at every sample).
    pub ended: Option<Box<InstanceEnd>>,
    /// Stops skipped over (missed) at this sample, in order.
    pub skipped: std::ops::Range<usize>,
    /// The stop whose instance started at this sample.
    pub started: Option<usize>,
}

#[derive(Clone, Copy, Debug)]
struct Point {
    p: P2,
    count: u32,
}

#[derive(Clone, Debug)]
struct Instance {
    stop: usize,
    t_start: f64,
    last_near: f64,
    saw_hover: bool,
    best: Option<usize>,
    n_candidates: usize,
}

/// The warning about consecutive stops of `plan` closer than 2γ, if any are: it names the
/// closest pair, counts the others and says how far γ would have to shrink. Hovering within
/// γ of one, the filtered UWB can come within γ of the other: that ends the first one's
/// instance (SPEC §6, "y_u comes within γ of s_{i+1}"), at once when they are closer than
/// γ, and a stop left no estimate is reported missed. The plan is valid (a stop may be
/// planned anywhere), so this only warns.
pub fn close_stops(plan: &[P2], gamma_mm: f64) -> Option<String> {
    let close: Vec<(usize, f64)> = plan
        .windows(2)
        .enumerate()
        .map(|(k, w)| (k, (w[1] - w[0]).norm()))
        .filter(|&(_, d)| d < 2.0 * gamma_mm)
        .collect();
    let &(k, d) = close.iter().min_by(|a, b| a.1.total_cmp(&b.1))?;
    let others = match close.len() - 1 {
        0 => String::new(),
        1 => " (and 1 more pair)".to_string(),
        n => format!(" (and {n} more pairs)"),
    };
    let remedy = if d >= 1.0 {
        format!("detector.gamma_mm below {:.0} keeps them apart", d / 2.0)
    } else {
        "one stop there instead of two keeps the detector from ending it at once".into()
    };
    Some(format!(
        "the plan's stops {k} and {} are {d:.0} mm apart{others}, less than 2γ = {:.0} mm: hovering at one, the filtered UWB can come within γ of the other, which ends its stop's instance (SPEC §6) and may leave it missed; {remedy}",
        k + 1,
        2.0 * gamma_mm,
    ))
}

/// Algorithm 1 over a whole plan: one instance per stop, in order, never stalling.
#[derive(Clone, Debug)]
pub struct Detector {
    cfg: DetectorConfig,
    plan: Vec<P2>,
    next: usize,
    last_ended: Option<usize>,
    active: Option<Instance>,
    points: Vec<Point>,
    grid: HashMap<(i64, i64), Vec<u32>, CellHash>,
    /// The plan's stops by cell of side γ, so the skip rule looks only at stops near the
    /// drone instead of scanning the rest of the plan on every hovering sample.
    stops: StopIndex,
}

/// Points (a plan's stops) by square cell of a side, to find those near a position
/// without scanning them all.
#[derive(Clone, Debug)]
pub(crate) struct StopIndex {
    side: f64,
    by_cell: HashMap<(i64, i64), Vec<usize>, CellHash>,
}

impl StopIndex {
    /// `points` indexed by cell of side `side` (positive).
    pub(crate) fn new(points: &[P2], side: f64) -> Self {
        let mut by_cell: HashMap<(i64, i64), Vec<usize>, CellHash> = HashMap::default();
        for (j, &s) in points.iter().enumerate() {
            by_cell.entry(cell_of(s, side)).or_default().push(j);
        }
        Self { side, by_cell }
    }

    /// Calls `f` on the index of every point within one cell of `p`: a superset of those
    /// within `side` of it.
    pub(crate) fn near(&self, p: P2, mut f: impl FnMut(usize)) {
        let (cx, cy) = cell_of(p, self.side);
        for dx in -1..=1 {
            for dy in -1..=1 {
                let key = (cx.saturating_add(dx), cy.saturating_add(dy));
                if let Some(v) = self.by_cell.get(&key) {
                    v.iter().for_each(|&j| f(j));
                }
            }
        }
    }
}

/// A cheap hasher for grid cells (multiply–rotate, as in FxHash): cell keys come from
/// positions within γ of a stop, so SipHash's flooding resistance buys nothing here.
#[derive(Clone, Copy, Debug, Default)]
pub struct CellHash;

impl std::hash::BuildHasher for CellHash {
    type Hasher = CellHasher;
    fn build_hasher(&self) -> CellHasher {
        CellHasher(0)
    }
}

/// The hasher of [`CellHash`].
#[derive(Clone, Copy, Debug)]
pub struct CellHasher(u64);

impl std::hash::Hasher for CellHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(u64::from(b));
        }
    }
    fn write_i64(&mut self, v: i64) {
        self.write_u64(v as u64);
    }
    fn write_u64(&mut self, v: u64) {
        self.0 = (self.0.rotate_left(5) ^ v).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
}

/// For each of `points`, the index of the first point within `radius` (mm) of it, itself
/// when none comes before: the stops at one place, lap after lap, share the index. Near
/// linear in the points (a `StopIndex` of cell `radius`), where a scan of the earlier
/// points would be quadratic.
pub fn first_within(points: &[P2], radius: f64) -> Vec<usize> {
    let index = StopIndex::new(points, radius.max(1e-6));
    points
        .iter()
        .enumerate()
        .map(|(i, &p)| {
            let mut first = i;
            index.near(p, |j| {
                if j < first && (points[j] - p).norm() <= radius {
                    first = j;
                }
            });
            first
        })
        .collect()
}

fn cell_of(p: P2, side: f64) -> (i64, i64) {
    // `as` saturates, so even a far-off position gives a valid (if shared) cell.
    ((p.x / side).floor() as i64, (p.y / side).floor() as i64)
}

impl Detector {
    /// A detector for the plan (stops in flight order, mm).
    pub fn new(cfg: DetectorConfig, plan: Vec<P2>) -> Self {
        Self {
            next: 0,
            last_ended: None,
            active: None,
            points: Vec::new(),
            grid: HashMap::default(),
            stops: StopIndex::new(&plan, cfg.gamma_mm.max(1e-6)),
            cfg,
            plan,
        }
    }

    /// The plan.
    pub fn plan(&self) -> &[P2] {
        &self.plan
    }

    /// The stop whose instance is active, if any.
    pub fn active_stop(&self) -> Option<usize> {
        self.active.as_ref().map(|a| a.stop)
    }

    /// The stop being hovered at or approached: the active one, else the next to start.
    pub fn current_stop(&self) -> Option<usize> {
        self.active_stop()
            .or((self.next < self.plan.len()).then_some(self.next))
    }

    /// Whether every stop has been resolved.
    pub fn done(&self) -> bool {
        self.active.is_none() && self.next >= self.plan.len()
    }

    /// Processes one observation: termination tests of the active instance, then start or
    /// skip, then insertion into L (SPEC §6 order).
    pub fn step(&mut self, obs: &Obs) -> Step {
        let mut out = Step {
            skipped: self.next..self.next,
            ..Step::default()
        };
        let t = obs.t();
        if let Some(reason) = self.termination(obs) {
            out.ended = self.end(t, reason).map(Box::new);
        }
        if self.active.is_none() && out.ended.is_none() {
            self.start_or_skip(obs, &mut out);
        }
        if let (Some(inst), Obs::Uwb { y_u, .. }) = (self.active.as_ref(), obs) {
            if near(*y_u, self.plan[inst.stop], self.cfg.gamma_mm) {
                if let Some(reason) = self.insert(*y_u) {
                    out.ended = self.end(t, reason).map(Box::new);
                }
            }
        }
        out
    }

    /// Ends the active instance at the end of data.
    pub fn finish(&mut self, t: f64) -> Option<InstanceEnd> {
        self.end(t, EndReason::EndOfData)
    }

    fn termination(&mut self, obs: &Obs) -> Option<EndReason> {
        let cfg = &self.cfg;
        let inst = self.active.as_mut()?;
        let t = obs.t();
        let s = self.plan[inst.stop];
        if obs.within(s, cfg.gamma_mm) {
            inst.last_near = t;
        } else if t - inst.last_near >= cfg.absent_s {
            return Some(EndReason::Absent);
        }
        if let Obs::Vo { speed: Some(v), .. } = *obs {
            if v < cfg.hover_speed_mm_s {
                inst.saw_hover = true;
            } else if inst.saw_hover && v > cfg.depart_speed_mm_s {
                return Some(EndReason::Departure);
            }
        }
        if let (Some(next), Some(y_u)) = (self.plan.get(inst.stop + 1), obs.y_u()) {
            if near(y_u, *next, cfg.gamma_mm) {
                return Some(EndReason::NextStop);
            }
        }
        None
    }

    fn start_or_skip(&mut self, obs: &Obs, out: &mut Step) {
        let Some(&s) = self.plan.get(self.next) else {
            return;
        };
        let gamma = self.cfg.gamma_mm;
        if obs.within(s, gamma) {
            self.start(self.next, obs.t());
            out.started = Some(self.next);
            return;
        }
        // Skip only while the VO shows a hover: otherwise the drone may just be flying past
        // a later stop on its way to this one.
        let hovering =
            matches!(*obs, Obs::Vo { speed: Some(v), .. } if v < self.cfg.hover_speed_mm_s);
        if !hovering {
            return;
        }
        let ignore = self.last_ended.map(|k| self.plan[k]);
        // The first later stop in plan order, as a scan of the plan would find it.
        let mut j = None::<usize>;
        for p in [obs.y_u(), obs.y_o()].into_iter().flatten() {
            self.stops.near(p, |k| {
                if k > self.next && j.is_none_or(|j| k < j) {
                    let sk = self.plan[k];
                    let near_last = ignore.is_some_and(|sl| near(sk, sl, gamma));
                    if !near_last && obs.within(sk, gamma) {
                        j = Some(k);
                    }
                }
            });
        }
        if let Some(j) = j {
            out.skipped = self.next..j;
            self.start(j, obs.t());
            out.started = Some(j);
        }
    }

    fn start(&mut self, stop: usize, t: f64) {
        self.points.clear();
        self.grid.clear();
        self.next = stop;
        self.active = Some(Instance {
            stop,
            t_start: t,
            last_near: t,
            saw_hover: false,
            best: None,
            n_candidates: 0,
        });
    }

    fn cell(&self, p: P2) -> (i64, i64) {
        // Points are within γ of a stop, so the cell indices are small and finite.
        cell_of(p, self.cfg.alpha_mm)
    }

    /// Inserts z into L and updates the counts; returns a termination reason if K2 or the
    /// cap was reached.
    ///
    /// The neighbour loop has no branch on a neighbour's distance: at a hover about half
    /// the points of the nine cells lie within α of the new one, in no order a branch
    /// predictor can learn, and its misses cost more than adding the comparison's 0 or 1
    /// to the counts and selecting the running best (highest count, ties to the earliest
    /// point) by value (docs/performance-history.md, "Session 20").
    fn insert(&mut self, z: P2) -> Option<EndReason> {
        let (k1, k2, alpha) = (self.cfg.k1, self.cfg.k2, self.cfg.alpha_mm);
        let alpha2 = alpha * alpha;
        let idx = self.points.len();
        let (cx, cy) = self.cell(z);
        let inst = self.active.as_mut()?;
        // No best yet: any point beats (index past every point, count 0).
        let (mut bi, mut bc) = inst
            .best
            .map_or((usize::MAX, 0), |b| (b, self.points[b].count));
        let (mut count, mut new_candidates) = (0u32, 0usize);
        for dx in -1..=1 {
            for dy in -1..=1 {
                let Some(cell) = self
                    .grid
                    .get(&(cx.saturating_add(dx), cy.saturating_add(dy)))
                else {
                    continue;
                };
                for &j in cell {
                    let j = j as usize;
                    let q = &mut self.points[j];
                    // Squared distances: no square root per neighbour.
                    let hit = (q.p - z).norm_squared() <= alpha2;
                    let c = q.count + u32::from(hit);
                    q.count = c;
                    count += u32::from(hit);
                    new_candidates += usize::from(hit & (c == k1));
                    let better = hit & beats(c, j, bc, bi);
                    bi = if better { j } else { bi };
                    bc = if better { c } else { bc };
                }
            }
        }
        self.points.push(Point { p: z, count });
        inst.n_candidates += new_candidates + usize::from(count >= k1);
        if beats(count, idx, bc, bi) {
            (bi, bc) = (idx, count);
        }
        inst.best = Some(bi);
        self.grid.entry((cx, cy)).or_default().push(idx as u32);
        if bc >= k2 {
            Some(EndReason::K2)
        } else if self.points.len() >= self.cfg.max_points {
            Some(EndReason::Cap)
        } else {
            None
        }
    }

    /// Ends the active instance, if any.
    fn end(&mut self, t: f64, reason: EndReason) -> Option<InstanceEnd> {
        let inst = self.active.take()?;
        let k2_reached = matches!(reason, EndReason::K2 | EndReason::Cap);
        self.last_ended = Some(inst.stop);
        self.next = inst.stop + 1;
        Some(InstanceEnd {
            stop: inst.stop,
            t_start: inst.t_start,
            t_end: t,
            // argmax over C equals argmax over L whenever C is non-empty (counts only
            // grow, and C holds every point with a count ≥ K1), so one running best serves
            // both cases of SPEC §6.
            estimate: inst.best.map(|b| self.points[b].p),
            source: if k2_reached {
                StopSource::Cluster
            } else {
                StopSource::Density
            },
            n_points: self.points.len(),
            k2_reached,
            reason,
            had_candidates: inst.n_candidates > 0,
        })
    }
}

/// Whether point `j` with count `c` takes the best's place from point `b` with count `cb`:
/// the highest count, ties to the earliest point. Without short-circuits, so that the
/// neighbour loop compiles it to flags rather than branches.
#[inline(always)]
fn beats(c: u32, j: usize, cb: u32, b: usize) -> bool {
    (c > cb) | ((c == cb) & (j < b))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::types::p2;

    #[test]
    fn first_within_is_the_scan_of_the_earlier_points() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for radius in [10.0, 100.0, 250.0] {
            // Laps of a plan with a few hundred stops, each visit off by up to 40 mm.
            let base: Vec<P2> = (0..300)
                .map(|_| p2(rng.gen_range(-3e3..3e3), rng.gen_range(-3e3..3e3)))
                .collect();
            let points: Vec<P2> = (0..3)
                .flat_map(|_| base.clone())
                .map(|p| p + p2(rng.gen_range(-40.0..40.0), rng.gen_range(-40.0..40.0)))
                .collect();
            let scan: Vec<usize> = (0..points.len())
                .map(|i| {
                    (0..=i)
                        .find(|&j| (points[j] - points[i]).norm() <= radius)
                        .unwrap_or(i)
                })
                .collect();
            assert_eq!(first_within(&points, radius), scan, "radius {radius}");
        }
    }

    #[test]
    fn consecutive_stops_within_two_gamma_are_named() {
        let plan = [
            P2::new(0.0, 0.0),
            P2::new(500.0, 0.0),
            P2::new(650.0, 0.0),
            P2::new(650.0, 190.0),
            P2::new(0.0, 0.0),
        ];
        // The closest pair named, the other one (190 mm) counted.
        let w = close_stops(&plan, 100.0).expect("a warning");
        assert!(
            w.starts_with("the plan's stops 1 and 2 are 150 mm apart (and 1 more pair), less than 2γ = 200 mm"),
            "{w}"
        );
        assert!(
            w.ends_with("detector.gamma_mm below 75 keeps them apart"),
            "{w}"
        );
        let w = close_stops(&plan[2..4], 100.0).expect("a warning");
        assert!(
            w.starts_with("the plan's stops 0 and 1 are 190 mm apart, less"),
            "{w}"
        );
        let w = close_stops(&[plan[1], plan[1], plan[2]], 100.0).expect("a warning");
        assert!(w.contains("are 0 mm apart (and 1 more pair)"), "{w}");
        assert!(
            w.ends_with("one stop there instead of two keeps the detector from ending it at once"),
            "{w}"
        );
        // 200 mm apart is not closer than 2γ, and the loop's return to its start is not
        // consecutive.
        assert_eq!(
            close_stops(&[plan[0], P2::new(200.0, 0.0), plan[0]], 100.0),
            None
        );
    }

    fn cfg(k1: u32, k2: u32) -> DetectorConfig {
        DetectorConfig {
            k1,
            k2,
            ..DetectorConfig::default()
        }
    }

    fn uwb(t: f64, x: f64, y: f64) -> Obs {
        Obs::Uwb { t, y_u: p2(x, y) }
    }

    #[test]
    fn vo_speed_is_spec_at_200_hz_and_defined_when_sparse() {
        let d = DetectorConfig::default();
        let run = |hz: f64, n: usize, gap_after: Option<(usize, f64)>, adaptive: bool| {
            let mut s = VoSpeed::new(&d, adaptive);
            let mut t = 0.0;
            let mut out = Vec::new();
            for k in 0..n {
                if gap_after.is_some_and(|(g, _)| g == k) {
                    t += gap_after.map_or(0.0, |g| g.1);
                }
                out.push(s.push(t, p2(300.0 * t, 0.0)));
                t += 1.0 / hz;
            }
            out
        };
        // 200 Hz: undefined until the window spans 0.15 s, then the speed.
        let fast = run(200.0, 100, None, true);
        assert_eq!(fast, run(200.0, 100, None, false));
        assert!(fast[..30].iter().all(Option::is_none));
        assert!(fast[30..]
            .iter()
            .all(|v| v.is_some_and(|v| (v - 300.0).abs() < 1e-6)));
        // 7.5 Hz: a window of 0.2 s never spans 0.15 s; the sample before it does.
        let sparse = run(7.5, 10, None, true);
        assert!(run(7.5, 10, None, false).iter().all(Option::is_none));
        assert!(sparse[..2].iter().all(Option::is_none));
        assert!(sparse[2..]
            .iter()
            .all(|v| v.is_some_and(|v| (v - 300.0).abs() < 1e-6)));
        // A gap longer than the window is not bridged: undefined again until it refills.
        let gap = run(200.0, 100, Some((50, 0.5)), true);
        assert!(gap[50..80].iter().all(Option::is_none) && gap[80].is_some());
    }

    #[test]
    fn known_mode_of_a_skewed_cloud() {
        // A dense core at (1000, 5) and a sparse tail to the right: the estimate is a point
        // of the core, not the centroid (which the tail drags right).
        let mut d = Detector::new(cfg(5, 10_000), vec![p2(1000.0, 0.0), p2(2000.0, 0.0)]);
        let mut t = 0.0;
        let mut pts = vec![];
        for k in 0..40 {
            pts.push(p2(1000.0 + (k % 5) as f64, 5.0 + (k % 3) as f64));
        }
        for k in 0..40 {
            pts.push(p2(1020.0 + 2.0 * k as f64, 0.0));
        }
        for p in pts {
            t += 0.04;
            d.step(&uwb(t, p.x, p.y));
        }
        let e = d.finish(t).expect("active");
        let s = e.estimate.expect("estimate");
        assert!((s - p2(1002.0, 6.0)).norm() < 4.0, "{s}");
        assert_eq!(e.source, StopSource::Density);
        assert_eq!(e.reason, EndReason::EndOfData);
        assert!(e.had_candidates);
    }

    #[test]
    fn ties_go_to_the_earliest_point() {
        let mut d = Detector::new(cfg(1, 100), vec![p2(0.0, 0.0)]);
        // Two separated pairs: every point has count 1.
        for (k, p) in [p2(0.0, 0.0), p2(5.0, 0.0), p2(50.0, 0.0), p2(55.0, 0.0)]
            .iter()
            .enumerate()
        {
            d.step(&uwb(k as f64 * 0.04, p.x, p.y));
        }
        let e = d.finish(1.0).expect("active");
        assert_eq!(e.estimate, Some(p2(0.0, 0.0)));
    }

    #[test]
    fn a_count_that_jumps_past_k2_ends_the_instance() {
        // k2 = 5: with identical points the best count goes 1, 2, ..; a point inserted
        // into a cloud of 6 raises counts from 5 to 6 at once, past "= K2".
        let mut d = Detector::new(cfg(2, 5), vec![p2(0.0, 0.0), p2(1000.0, 0.0)]);
        let mut ended = None;
        for k in 0..10 {
            let st = d.step(&uwb(k as f64 * 0.04, 1.0, 1.0));
            if st.ended.is_some() {
                ended = st.ended;
                break;
            }
        }
        let e = ended.expect("ended by K2");
        assert_eq!(e.reason, EndReason::K2);
        assert_eq!(e.source, StopSource::Cluster);
        assert_eq!(e.n_points, 6);
        // A count of ≥ K2 when checked with a tolerance ≥, even if = K2 was never hit.
        let mut d = Detector::new(cfg(1, 3), vec![p2(0.0, 0.0)]);
        // Build two separate clusters of 2, then one point in the middle of both: counts
        // jump from 1 to 2 while a new point gets 4 at once (4 ≥ 3, never = 3).
        for (k, p) in [p2(0.0, 0.0), p2(0.0, 1.0), p2(15.0, 0.0), p2(15.0, 1.0)]
            .iter()
            .enumerate()
        {
            assert!(d.step(&uwb(k as f64 * 0.04, p.x, p.y)).ended.is_none());
        }
        let st = d.step(&uwb(0.2, 7.5, 0.5));
        let e = st.ended.expect("K2 passed");
        assert_eq!(e.reason, EndReason::K2);
        assert_eq!(e.estimate, Some(p2(7.5, 0.5)));
    }

    #[test]
    fn departure_ends_the_instance() {
        let mut d = Detector::new(cfg(100, 500), vec![p2(0.0, 0.0), p2(2000.0, 0.0)]);
        d.step(&uwb(0.0, 0.0, 0.0));
        let vo = |t: f64, v: f64| Obs::Vo {
            t,
            y_o: Some(p2(0.0, 0.0)),
            y_u: Some(p2(0.0, 0.0)),
            speed: Some(v),
        };
        assert!(d.step(&vo(0.1, 100.0)).ended.is_none(), "no hover seen yet");
        assert!(d.step(&vo(0.2, 10.0)).ended.is_none());
        assert!(d.step(&vo(0.3, 50.0)).ended.is_none(), "hysteresis");
        let e = d.step(&vo(0.4, 90.0)).ended.expect("departed");
        assert_eq!(e.reason, EndReason::Departure);
        assert_eq!(e.source, StopSource::Density);
    }

    #[test]
    fn absence_ends_the_instance() {
        let mut d = Detector::new(cfg(100, 500), vec![p2(0.0, 0.0), p2(2000.0, 0.0)]);
        d.step(&uwb(0.0, 0.0, 0.0));
        assert!(d.step(&uwb(0.2, 500.0, 0.0)).ended.is_none());
        let e = d.step(&uwb(0.31, 500.0, 0.0)).ended.expect("absent");
        assert_eq!(e.reason, EndReason::Absent);
        assert_eq!(e.estimate, Some(p2(0.0, 0.0)));
    }

    #[test]
    fn next_stop_ends_the_instance() {
        let mut d = Detector::new(cfg(100, 500), vec![p2(0.0, 0.0), p2(150.0, 0.0)]);
        d.step(&uwb(0.0, 0.0, 0.0));
        d.step(&uwb(0.04, 40.0, 0.0));
        let st = d.step(&uwb(0.08, 60.0, 0.0));
        assert_eq!(st.ended.expect("next").reason, EndReason::NextStop);
        // The next instance starts on the next sample, not on this one.
        assert_eq!(st.started, None);
        assert_eq!(d.step(&uwb(0.12, 60.0, 0.0)).started, Some(1));
    }

    #[test]
    fn end_of_data() {
        let mut d = Detector::new(cfg(100, 500), vec![p2(0.0, 0.0)]);
        assert!(d.finish(1.0).is_none());
        d.step(&uwb(0.0, 0.0, 0.0));
        assert_eq!(d.finish(1.0).expect("active").reason, EndReason::EndOfData);
        assert!(d.done());
    }

    #[test]
    fn the_point_cap_ends_the_instance() {
        let c = DetectorConfig {
            max_points: 50,
            ..DetectorConfig::default()
        };
        let mut d = Detector::new(c, vec![p2(0.0, 0.0)]);
        let mut n = 0;
        loop {
            n += 1;
            // Points spread on a 20 mm lattice: no neighbours, counts stay 0.
            let p = p2(
                20.0 * (n % 5) as f64 - 40.0,
                20.0 * ((n / 5) % 5) as f64 - 40.0,
            );
            if let Some(e) = d.step(&uwb(n as f64 * 0.01, p.x, p.y)).ended {
                assert_eq!(e.reason, EndReason::Cap);
                assert_eq!(e.n_points, 50);
                assert_eq!(e.source, StopSource::Cluster);
                break;
            }
            assert!(n < 50);
        }
    }

    #[test]
    fn a_missed_stop_does_not_stall_the_detector() {
        // Stop 1 is never visited (its UWB bias is larger than γ); the drone hovers at stop 2.
        let plan = vec![p2(0.0, 0.0), p2(1000.0, 0.0), p2(2000.0, 0.0)];
        let mut d = Detector::new(cfg(100, 500), plan);
        d.step(&uwb(0.0, 0.0, 0.0));
        let vo = |t: f64, x: f64, v: f64| Obs::Vo {
            t,
            y_o: Some(p2(x, 0.0)),
            y_u: Some(p2(x, 0.0)),
            speed: Some(v),
        };
        d.step(&vo(0.1, 0.0, 5.0));
        assert!(d.step(&vo(0.2, 0.0, 200.0)).ended.is_some());
        // Passing near stop 2 at speed does not skip stop 1.
        let st = d.step(&vo(3.0, 2000.0, 400.0));
        assert_eq!(st.started, None);
        // Hovering there does.
        let st = d.step(&vo(3.5, 2000.0, 5.0));
        assert_eq!(st.skipped, 1..2);
        assert_eq!(st.started, Some(2));
    }

    #[test]
    fn a_closed_plan_does_not_skip_to_its_return() {
        let plan = vec![p2(0.0, 0.0), p2(1000.0, 0.0), p2(0.0, 0.0)];
        let mut d = Detector::new(cfg(100, 500), plan);
        d.step(&uwb(0.0, 0.0, 0.0));
        let e = d.step(&uwb(0.5, 500.0, 0.0)).ended;
        assert!(e.is_some());
        let vo = Obs::Vo {
            t: 0.6,
            y_o: Some(p2(0.0, 0.0)),
            y_u: Some(p2(0.0, 0.0)),
            speed: Some(1.0),
        };
        let st = d.step(&vo);
        assert_eq!(st.started, None, "stop 2 is at the stop that just ended");
    }

    #[test]
    fn grid_counts_equal_brute_force() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let k1 = 12;
        let c = DetectorConfig {
            k1,
            k2: 1_000_000,
            ..DetectorConfig::default()
        };
        let mut d = Detector::new(c, vec![p2(0.0, 0.0)]);
        let mut pts = vec![];
        let mut max_count = 0;
        for k in 0..600 {
            // Whole millimetres now and then, so that some points coincide.
            let mut p = p2(rng.gen_range(-60.0..60.0), rng.gen_range(-60.0..60.0));
            if k % 3 == 0 {
                p = p2(p.x.round(), p.y.round());
            }
            pts.push(p);
            d.step(&uwb(k as f64 * 0.001, p.x, p.y));
            // Every count, the best point (highest count, ties to the earliest) and the
            // number of candidates (count ≥ K1) after each insertion.
            let counts: Vec<usize> = pts
                .iter()
                .enumerate()
                .map(|(i, p)| {
                    pts.iter()
                        .enumerate()
                        .filter(|&(j, q)| j != i && (p - q).norm() <= 10.0)
                        .count()
                })
                .collect();
            for (i, &n) in counts.iter().enumerate() {
                assert_eq!(d.points[i].count as usize, n, "point {i} after {k}");
            }
            let top = *counts.iter().max().unwrap();
            max_count = max_count.max(top);
            let inst = d.active.as_ref().unwrap();
            assert_eq!(
                inst.best,
                counts.iter().position(|&n| n == top),
                "after {k}"
            );
            let candidates = counts.iter().filter(|&&n| n >= k1 as usize).count();
            assert_eq!(inst.n_candidates, candidates, "after {k}");
        }
        assert!(max_count > k1 as usize, "{max_count}");
    }
}

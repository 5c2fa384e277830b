//! Component A of the paper: the CTRA extended Kalman filter (SPEC §4).
//!
//! The filter is a small state machine the caller drives: [`Ctra::predict`] to a
//! timestamp, then [`Ctra::update`] with a masked six-vector of derived measurements
//! (see [`crate::derive`]). Units are mm, mm/s, mm/s², rad, rad/s and seconds.
//!
//! The motion model integrates speed and course exactly over the step:
//! `x' = x + v·C0 + a·C1`, `y' = y + v·S0 + a·S1`, with `C_n = ∫₀ᵀ τⁿ cos(ψ+ωτ) dτ` and
//! `S_n = ∫₀ᵀ τⁿ sin(ψ+ωτ) dτ` (SPEC §4). For `|ωT| ≤ 1e-3` a series replaces the closed
//! forms, so the state is never nudged away from ω = 0.

use nalgebra::{SMatrix, SVector};

use crate::config::{EkfConfig, MotionModel};

/// The CTRA state `(x, y, v, ψ, ω, a)` in mm, mm/s, rad, rad/s, mm/s².
pub type State = SVector<f64, 6>;
/// A 6×6 covariance or Jacobian.
pub type Mat6 = SMatrix<f64, 6, 6>;

/// Index of x (mm) in [`State`].
pub const IX: usize = 0;
/// Index of y (mm) in [`State`].
pub const IY: usize = 1;
/// Index of the speed v (mm/s) in [`State`].
pub const IV: usize = 2;
/// Index of the course ψ (rad) in [`State`].
pub const IPSI: usize = 3;
/// Index of the turn rate ω (rad/s) in [`State`].
pub const IOMEGA: usize = 4;
/// Index of the tangential acceleration a (mm/s²) in [`State`].
pub const IA: usize = 5;

/// Below this |ωT| the series expansion of the integrals is used (SPEC §4).
pub const SERIES_LIMIT: f64 = 1e-3;

/// Wraps an angle to `[−π, π)`.
pub fn wrap_angle(a: f64) -> f64 {
    use std::f64::consts::PI;
    let w = (a + PI).rem_euclid(2.0 * PI) - PI;
    // rem_euclid can return exactly 2π for tiny negative inputs through rounding.
    if w >= PI {
        w - 2.0 * PI
    } else {
        w
    }
}

/// `sin θ` and `cos θ` of the last angle asked for, computed once per angle: for an angle
/// that changes rarely but is rotated by on every sample (the filter's course between UWB
/// fixes, a VO session's rotation). Keyed by the angle's bits, so it never goes stale.
#[derive(Clone, Debug)]
pub(crate) struct SinCos(std::cell::Cell<[f64; 3]>);

impl SinCos {
    pub(crate) fn new() -> Self {
        Self(std::cell::Cell::new([f64::NAN; 3]))
    }

    /// `(sin θ, cos θ)`.
    pub(crate) fn of(&self, theta: f64) -> (f64, f64) {
        let [t, s, c] = self.0.get();
        if t.to_bits() == theta.to_bits() {
            return (s, c);
        }
        let (s, c) = theta.sin_cos();
        self.0.set([theta, s, c]);
        (s, c)
    }
}

/// The integrals `C_n`, `S_n` (n = 0, 1, 2) of SPEC §4.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TurnIntegrals {
    /// `C_n = ∫₀ᵀ τⁿ cos(ψ+ωτ) dτ`.
    pub c: [f64; 3],
    /// `S_n = ∫₀ᵀ τⁿ sin(ψ+ωτ) dτ`.
    pub s: [f64; 3],
}

impl TurnIntegrals {
    /// Computes the integrals for course `psi`, turn rate `omega` over `t` seconds.
    pub fn new(psi: f64, omega: f64, t: f64) -> Self {
        let (sp, cp) = psi.sin_cos();
        Self::with_trig::<3>(psi, sp, cp, omega, t)
    }

    /// The first `N` (2 or 3) integrals of each kind, with `sin ψ` and `cos ψ` already
    /// computed; the others 0. A position needs n = 0, 1 only (the Jacobian also n = 2);
    /// each one is computed as in the full set, bit for bit.
    #[inline(always)]
    fn with_trig<const N: usize>(psi: f64, sp: f64, cp: f64, omega: f64, t: f64) -> Self {
        if (omega * t).abs() > SERIES_LIMIT {
            Self::closed_trig::<N>(psi, sp, cp, omega, t)
        } else {
            Self::series_trig::<N>(sp, cp, omega, t)
        }
    }

    /// The closed forms, valid for ω ≠ 0.
    pub fn closed(psi: f64, omega: f64, t: f64) -> Self {
        let (sp, cp) = psi.sin_cos();
        Self::closed_trig::<3>(psi, sp, cp, omega, t)
    }

    #[inline(always)]
    fn closed_trig<const N: usize>(psi: f64, s0p: f64, c0p: f64, omega: f64, t: f64) -> Self {
        let (s1p, c1p) = (psi + omega * t).sin_cos();
        let c0 = (s1p - s0p) / omega;
        let s0 = (c0p - c1p) / omega;
        let c1 = (t * s1p - s0) / omega;
        let s1 = (c0 - t * c1p) / omega;
        let (c2, s2) = if N > 2 {
            (
                (t * t * s1p - 2.0 * s1) / omega,
                (2.0 * c1 - t * t * c1p) / omega,
            )
        } else {
            (0.0, 0.0)
        };
        Self {
            c: [c0, c1, c2],
            s: [s0, s1, s2],
        }
    }

    /// The series expansion to third order in ω, used for small |ωT|.
    pub fn series(psi: f64, omega: f64, t: f64) -> Self {
        let (sp, cp) = psi.sin_cos();
        Self::series_trig::<3>(sp, cp, omega, t)
    }

    #[inline(always)]
    fn series_trig<const N: usize>(sp: f64, cp: f64, omega: f64, t: f64) -> Self {
        let mut c = [0.0; 3];
        let mut s = [0.0; 3];
        for n in 0..N as i32 {
            let nf = n as f64;
            let e = t.powi(n + 1) / (nf + 1.0) - omega * omega * t.powi(n + 3) / (2.0 * (nf + 3.0));
            let o = omega * t.powi(n + 2) / (nf + 2.0)
                - omega.powi(3) * t.powi(n + 4) / (6.0 * (nf + 4.0));
            c[n as usize] = cp * e - sp * o;
            s[n as usize] = sp * e + cp * o;
        }
        Self { c, s }
    }
}

/// The motion model g of SPEC §4 applied to `s` over `t` seconds.
pub fn motion(s: &State, t: f64, model: MotionModel) -> State {
    motion_with(s, &TurnIntegrals::new(s[IPSI], s[IOMEGA], t), t, model)
}

/// [`motion`] with the turn integrals of `s` over `t` already computed.
fn motion_with(s: &State, ti: &TurnIntegrals, t: f64, model: MotionModel) -> State {
    let (dx, dy) = displacement(s, ti, model);
    State::new(
        s[IX] + dx,
        s[IY] + dy,
        s[IV] + s[IA] * t,
        wrap_angle(s[IPSI] + s[IOMEGA] * t),
        s[IOMEGA],
        s[IA],
    )
}

fn displacement(s: &State, ti: &TurnIntegrals, model: MotionModel) -> (f64, f64) {
    let (v, a) = (s[IV], s[IA]);
    match model {
        MotionModel::Ctra => (v * ti.c[0] + a * ti.c[1], v * ti.s[0] + a * ti.s[1]),
        MotionModel::Paper => (v * ti.c[0], v * ti.s[0]),
    }
}

/// The Jacobian of [`motion`] with respect to the state, at the prior `s` (SPEC §4).
pub fn jacobian(s: &State, t: f64, model: MotionModel) -> Mat6 {
    jacobian_with(s, &TurnIntegrals::new(s[IPSI], s[IOMEGA], t), t, model)
}

/// [`jacobian`] with the turn integrals of `s` over `t` already computed.
fn jacobian_with(s: &State, ti: &TurnIntegrals, t: f64, model: MotionModel) -> Mat6 {
    let (dx, dy) = displacement(s, ti, model);
    let (v, a) = (s[IV], s[IA]);
    let (c, sn) = (ti.c, ti.s);
    let mut f = Mat6::identity();
    f[(IX, IV)] = c[0];
    f[(IX, IPSI)] = -dy;
    f[(IY, IV)] = sn[0];
    f[(IY, IPSI)] = dx;
    match model {
        MotionModel::Ctra => {
            f[(IX, IOMEGA)] = -(v * sn[1] + a * sn[2]);
            f[(IX, IA)] = c[1];
            f[(IY, IOMEGA)] = v * c[1] + a * c[2];
            f[(IY, IA)] = sn[1];
        }
        MotionModel::Paper => {
            f[(IX, IOMEGA)] = -v * sn[1];
            f[(IY, IOMEGA)] = v * c[1];
        }
    }
    f[(IV, IA)] = t;
    f[(IPSI, IOMEGA)] = t;
    f
}

/// The prediction of a filter without a course ([`Ctra::course_unknown`]): takes out of
/// `f` what ties the position to the speed, turn and course (rows x and y, columns v, ψ,
/// ω, a) and returns what that part of `F P Fᵀ` adds to each axis's variance for a course
/// drawn uniformly: half its trace, which turning the course does not change (those rows
/// of F are a rotation by ψ of their value at ψ = 0).
fn without_course(f: &mut Mat6, p: &Mat6) -> f64 {
    const TIED: [usize; 4] = [IV, IPSI, IOMEGA, IA];
    let mut trace = 0.0;
    for row in [IX, IY] {
        for &i in &TIED {
            for &j in &TIED {
                trace += f[(row, i)] * p[(i, j)] * f[(row, j)];
            }
        }
    }
    for row in [IX, IY] {
        for &i in &TIED {
            f[(row, i)] = 0.0;
        }
    }
    0.5 * trace
}

/// `F P Fᵀ` for the Jacobian of [`jacobian_with`], which is the identity but for rows x
/// and y (columns v, ψ, ω, a), `F[v,a]` and `F[ψ,ω]`: the rows and then the columns that
/// F changes are combined, term by term in the order of the dense product, so the result
/// is bit for bit `f * p * f.transpose()` at a sixth of the multiplications.
fn propagate(p: &Mat6, f: &Mat6) -> Mat6 {
    let g = |i: usize, j: usize| f[(i, j)];
    let (xv, xp, xw, xa) = (g(IX, IV), g(IX, IPSI), g(IX, IOMEGA), g(IX, IA));
    let (yv, yp, yw, ya) = (g(IY, IV), g(IY, IPSI), g(IY, IOMEGA), g(IY, IA));
    let (va, pw) = (g(IV, IA), g(IPSI, IOMEGA));
    // Column-major: m[j][i] is element (i, j).
    let mut m = p.data.0;
    for col in &mut m {
        let c = *col;
        col[IX] = c[IX] + xv * c[IV] + xp * c[IPSI] + xw * c[IOMEGA] + xa * c[IA];
        col[IY] = c[IY] + yv * c[IV] + yp * c[IPSI] + yw * c[IOMEGA] + ya * c[IA];
        col[IV] = c[IV] + va * c[IA];
        col[IPSI] = c[IPSI] + pw * c[IOMEGA];
    }
    let c = m;
    for i in 0..6 {
        m[IX][i] = c[IX][i] + c[IV][i] * xv + c[IPSI][i] * xp + c[IOMEGA][i] * xw + c[IA][i] * xa;
        m[IY][i] = c[IY][i] + c[IV][i] * yv + c[IPSI][i] * yp + c[IOMEGA][i] * yw + c[IA][i] * ya;
        m[IV][i] = c[IV][i] + c[IA][i] * va;
        m[IPSI][i] = c[IPSI][i] + c[IOMEGA][i] * pw;
    }
    Mat6::from_data(nalgebra::ArrayStorage(m))
}

/// Which of the six measurement components are present (SPEC §4 "mask").
pub type Mask = [bool; 6];

/// Mask with only x and y measured.
pub const MASK_XY: Mask = [true, true, false, false, false, false];

/// A failure of the update: the innovation covariance was not positive definite.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct NotPositiveDefinite;

/// The resolved noise matrices of SPEC §4 after `noise_order` and `rate_scale`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Noise {
    /// Process noise per nominal step T0 (diagonal).
    pub q: [f64; 6],
    /// Measurement noise (diagonal).
    pub r: [f64; 6],
    /// Initial covariance diagonal.
    pub p0: [f64; 6],
    /// Nominal step T0 in seconds that `q` refers to.
    pub t0_s: f64,
}

impl Noise {
    /// Resolves the printed Q, R and P0 with the configured reading (SPEC §4): swap the
    /// 3rd and 4th entries of Q and R for `noise_order = "notebook"`, then multiply the
    /// v and a entries of Q, R and P0 by `rate_scale²`.
    pub fn from_config(cfg: &EkfConfig) -> Self {
        let mut q = cfg.q;
        let mut r = cfg.r;
        let mut p0 = [cfg.p0; 6];
        if cfg.noise_order == crate::config::NoiseOrder::Notebook {
            q.swap(2, 3);
            r.swap(2, 3);
        }
        let k = cfg.rate_scale * cfg.rate_scale;
        for m in [&mut q, &mut r, &mut p0] {
            m[IV] *= k;
            m[IA] *= k;
        }
        Self {
            q,
            r,
            p0,
            t0_s: cfg.t0_s,
        }
    }
}

/// The CTRA EKF: state, covariance and the time of the last sample.
#[derive(Clone, Debug)]
pub struct Ctra {
    /// Posterior state.
    pub s: State,
    /// Posterior covariance.
    pub p: Mat6,
    /// Timestamp (s) the state refers to.
    pub t_s: f64,
    model: MotionModel,
    noise: Noise,
    /// `sin ψ`, `cos ψ`: every prediction to a VO timestamp needs them, and ψ only
    /// changes at a UWB fix.
    trig: SinCos,
    /// Whether ψ is a course, as SPEC §4 takes it from the start; false from
    /// [`Ctra::course_unknown`] until an update measures ψ.
    course_known: bool,
}

impl Ctra {
    /// A filter at state `s`, time `t_s`, with `P = P0`.
    pub fn new(s: State, t_s: f64, model: MotionModel, noise: Noise) -> Self {
        Self {
            s,
            p: Mat6::from_diagonal(&SVector::from(noise.p0)),
            t_s,
            model,
            noise,
            trig: SinCos::new(),
            course_known: true,
        }
    }

    /// Beyond SPEC (`ekf.init_course = "unknown"`): the filter starts with no course
    /// rather than SPEC §4's ψ = 0, for a state whose v and a are 0 (an initialisation
    /// without a measured ψ). SPEC's prior puts P0's speed along ψ = 0, the world's x axis,
    /// so until §5 first measures a course the position's covariance grows along x only and
    /// its x innovations alone move the speed: the first fixes of a flight are filtered
    /// one way along x and another along y, and a facility whose axes point elsewhere gets
    /// another run. Here, until an update measures ψ, the prediction spreads the speed's
    /// share of the position covariance evenly over both axes, as for a course drawn
    /// uniformly, and ties no position to the speed: v and a stay 0 and the position's
    /// mean stays put, whichever way the axes point.
    pub fn course_unknown(mut self) -> Self {
        self.course_known = false;
        self
    }

    /// Whether ψ is a course (false only after [`Ctra::course_unknown`], until an
    /// update measures ψ).
    pub fn course_known(&self) -> bool {
        self.course_known
    }

    /// The first `N` turn integrals from the current state over `t` seconds
    /// ([`TurnIntegrals::with_trig`]).
    fn integrals<const N: usize>(&self, t: f64) -> TurnIntegrals {
        let (psi, omega) = (self.s[IPSI], self.s[IOMEGA]);
        let (sp, cp) = self.trig.of(psi);
        TurnIntegrals::with_trig::<N>(psi, sp, cp, omega, t)
    }

    /// Resets the state to `s` and the covariance to P0, keeping the time (SPEC §4 restart).
    pub fn reset(&mut self, s: State) {
        self.s = s;
        self.p = Mat6::from_diagonal(&SVector::from(self.noise.p0));
    }

    /// Propagates to `t_s`: `P⁻ = F P Fᵀ + Q·(T/T0)`. A non-positive step does nothing
    /// (equal timestamps: no prediction, SPEC §4).
    pub fn predict(&mut self, t_s: f64) {
        let t = t_s - self.t_s;
        if t <= 0.0 {
            return;
        }
        let ti = self.integrals::<3>(t);
        let mut f = jacobian_with(&self.s, &ti, t, self.model);
        let spread = if self.course_known {
            0.0
        } else {
            without_course(&mut f, &self.p)
        };
        self.s = motion_with(&self.s, &ti, t, self.model);
        let scale = t / self.noise.t0_s;
        let q = Mat6::from_diagonal(&(SVector::from(self.noise.q) * scale));
        self.p = propagate(&self.p, &f) + q;
        if spread > 0.0 {
            self.p[(IX, IX)] += spread;
            self.p[(IY, IY)] += spread;
        }
        self.t_s = t_s;
    }

    /// Masked update with measurement `u` (SPEC §4): wrapped ψ innovation, Cholesky gain,
    /// Joseph-form covariance, symmetrised. On failure the filter is unchanged.
    ///
    /// H selects rows of I, so every product with H is a selection: S = `P[m,m] + R[m]` is
    /// factored by Cholesky, Kᵀ = S⁻¹ H P by two triangular solves, and the Joseph form
    /// (I − KH) P (I − KH)ᵀ + K R Kᵀ is expanded as A + B Kᵀ with A = P − K H P and
    /// B = K R − A Hᵀ: two 6×6 products instead of three, and no generic matrix code.
    ///
    /// A filter without a course ([`Ctra::course_unknown`]) takes the first ψ measured as
    /// its prior's: with no course there is no innovation in ψ, and SPEC's ψ = 0 would
    /// leave a share R/(P + R) of itself in the posterior.
    pub fn update(&mut self, u: &State, mask: &Mask) -> Result<(), NotPositiveDefinite> {
        if self.course_known || !mask[IPSI] {
            return self.update_masked(u, mask);
        }
        let psi = self.s[IPSI];
        self.s[IPSI] = u[IPSI];
        let r = self.update_masked(u, mask);
        if r.is_err() {
            self.s[IPSI] = psi;
        }
        r
    }

    /// [`Ctra::update`] from the prior as it is.
    // The factorisation and the solves index two arrays by the same counters: written as
    // the textbook loops.
    #[allow(clippy::needless_range_loop)]
    fn update_masked(&mut self, u: &State, mask: &Mask) -> Result<(), NotPositiveDefinite> {
        // Fixed 6×6 loops (unrolled by the compiler) with the unmeasured components
        // padded: their rows of S are those of the identity and their rows of P[m,:] and
        // columns of K are zero, which leaves the measured block exactly as it is.
        let on: [f64; 6] = std::array::from_fn(|i| if mask[i] { 1.0 } else { 0.0 });
        // Column-major: p[j][i] is element (i, j); P is symmetric.
        let p = &self.p.data.0;
        let mut resid = [0.0; 6];
        let mut r = [0.0; 6];
        for i in 0..6 {
            if mask[i] {
                resid[i] = u[i] - self.s[i];
                r[i] = self.noise.r[i];
            }
        }
        if mask[IPSI] {
            resid[IPSI] = wrap_angle(resid[IPSI]);
        }
        // S = P[m,m] + R[m], padded with the identity, and H P, both column-major; the
        // factorisation and the solves below then run on plain arrays with constant
        // bounds, which the compiler unrolls (multiplying by `on` = 1 is exact, so a full
        // mask gives the same bits as no mask at all).
        let mut sm = [[0.0; 6]; 6];
        let mut hp = [[0.0; 6]; 6];
        for j in 0..6 {
            for i in 0..6 {
                sm[j][i] = p[j][i] * on[i] * on[j];
                hp[j][i] = p[j][i] * on[i];
            }
            sm[j][j] = if mask[j] { p[j][j] + r[j] } else { 1.0 };
        }
        // Cholesky S = L Lᵀ (lower, row-major l[i][j]); the `k < j` guards keep the
        // textbook order of the sums inside loops of constant length.
        let mut l = [[0.0; 6]; 6];
        for j in 0..6 {
            let mut d = sm[j][j];
            for k in 0..6 {
                if k < j {
                    d -= l[j][k] * l[j][k];
                }
            }
            if d.is_nan() || d <= 0.0 {
                return Err(NotPositiveDefinite);
            }
            let djj = d.sqrt();
            l[j][j] = djj;
            for i in 0..6 {
                if i > j {
                    let mut v = sm[j][i];
                    for k in 0..6 {
                        if k < j {
                            v -= l[i][k] * l[j][k];
                        }
                    }
                    l[i][j] = v / djj;
                }
            }
        }
        // kt[k] = row k of Kᵀ = column k of K: solve L Lᵀ Kᵀ = H P (zero rows where
        // unmeasured, so those columns of K are zero).
        let mut kt = [[0.0; 6]; 6];
        for c in 0..6 {
            let mut y = [0.0; 6];
            for i in 0..6 {
                let mut v = hp[c][i];
                for k in 0..6 {
                    if k < i {
                        v -= l[i][k] * y[k];
                    }
                }
                y[i] = v / l[i][i];
            }
            for i in (0..6).rev() {
                let mut v = y[i];
                for k in 0..6 {
                    if k > i {
                        v -= l[k][i] * kt[k][c];
                    }
                }
                kt[i][c] = v / l[i][i];
            }
        }
        let mut s_new = self.s;
        for (ktk, rk) in kt.iter().zip(resid) {
            for (s, k) in s_new.iter_mut().zip(ktk) {
                *s += k * rk;
            }
        }
        // A = P − K H P, column-major like P.
        let mut a = *p;
        for (j, col) in a.iter_mut().enumerate() {
            for (k, ktk) in kt.iter().enumerate() {
                let hp = p[j][k] * on[k];
                for (v, kik) in col.iter_mut().zip(ktk) {
                    *v -= kik * hp;
                }
            }
        }
        // B = K R − A Hᵀ (by component k: b[k][i]); where k is unmeasured its column of K
        // is zero and so is its term of B Kᵀ.
        let mut b = [[0.0; 6]; 6];
        for k in 0..6 {
            for i in 0..6 {
                b[k][i] = kt[k][i] * r[k] - a[k][i];
            }
        }
        // P' = A + B Kᵀ, then symmetrised.
        let mut pn = a;
        for (j, col) in pn.iter_mut().enumerate() {
            for (bk, ktk) in b.iter().zip(&kt) {
                let kjk = ktk[j];
                for (v, bki) in col.iter_mut().zip(bk) {
                    *v += bki * kjk;
                }
            }
        }
        let mut sym = [[0.0; 6]; 6];
        for j in 0..6 {
            for i in 0..6 {
                sym[j][i] = (pn[j][i] + pn[i][j]) * 0.5;
            }
        }
        let finite =
            s_new.iter().all(|v| v.is_finite()) && sym.iter().flatten().all(|v| v.is_finite());
        if !finite {
            return Err(NotPositiveDefinite);
        }
        self.s = s_new;
        self.s[IPSI] = wrap_angle(self.s[IPSI]);
        self.p = Mat6::from_data(nalgebra::ArrayStorage(sym));
        self.course_known |= mask[IPSI];
        Ok(())
    }

    /// The position (mm) predicted to `t_s`, with the horizon clamped to `[0, 0.2]` s
    /// (SPEC §4: comparisons at VO timestamps).
    pub fn position_at(&self, t_s: f64) -> [f64; 2] {
        let dt = (t_s - self.t_s).clamp(0.0, 0.2);
        if dt == 0.0 {
            return [self.s[IX], self.s[IY]];
        }
        let ti = self.integrals::<2>(dt);
        let (dx, dy) = displacement(&self.s, &ti, self.model);
        [self.s[IX] + dx, self.s[IY] + dy]
    }

    /// Posterior position (mm).
    pub fn position(&self) -> [f64; 2] {
        [self.s[IX], self.s[IY]]
    }

    /// The motion model in use.
    pub fn model(&self) -> MotionModel {
        self.model
    }

    /// The resolved noise.
    pub fn noise(&self) -> &Noise {
        &self.noise
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    fn noise() -> Noise {
        Noise::from_config(&EkfConfig::default())
    }

    fn numeric_jacobian(s: &State, t: f64, model: MotionModel) -> Mat6 {
        let mut j = Mat6::zeros();
        for c in 0..6 {
            // g depends on the angles ψ and ω through sines of ψ + ωτ (τ ≤ 0.2 s), whose
            // closed forms carry rounding of ~1e-9 mm near the series switch: over a 2e-6
            // step that is a 5e-4 error in the quotient, above the test's tolerance. A 1e-4
            // step keeps the rounding near 1e-5 and the truncation (h²/6 · ∂³g, at most
            // ~3e-7 here) below it. g is affine in the other components.
            let h = if c == IPSI || c == IOMEGA {
                1e-4
            } else {
                1e-6 * (1.0 + s[c].abs())
            };
            let mut sp = *s;
            let mut sm = *s;
            sp[c] += h;
            sm[c] -= h;
            let gp = motion(&sp, t, model);
            let gm = motion(&sm, t, model);
            for r in 0..6 {
                let mut d = gp[r] - gm[r];
                if r == IPSI {
                    d = wrap_angle(d);
                }
                j[(r, c)] = d / (2.0 * h);
            }
        }
        j
    }

    /// The input CI's property run found (|ωT| ≈ 1.07e-3, just past the series switch): the
    /// analytic ∂x'/∂ω = −a S2 was right, and the numeric reference's 2e-6 step was noise.
    #[test]
    fn jacobian_matches_near_the_series_switch() {
        let s = State::new(
            0.0,
            0.0,
            0.0,
            0.0,
            -0.005639884507908244,
            335.16409336801775,
        );
        let t = 0.18951027814801485;
        let (ja, jn) = (
            jacobian(&s, t, MotionModel::Ctra),
            numeric_jacobian(&s, t, MotionModel::Ctra),
        );
        assert_relative_eq!(ja, jn, epsilon = 2e-5, max_relative = 1e-5);
        // −a S2 with S2 ≈ ω T⁴ / 4 at ψ = 0.
        assert_relative_eq!(
            ja[(IX, IOMEGA)],
            335.16409336801775 * 0.005639884507908244 * t.powi(4) / 4.0,
            max_relative = 1e-3
        );
    }

    proptest! {
        #[test]
        fn jacobian_matches_central_differences(
            x in -5000.0..5000.0f64, y in -5000.0..5000.0f64,
            v in -800.0..800.0f64, psi in -3.1..3.1f64,
            omega in prop_oneof![Just(0.0), -1e-6..1e-6f64, -2.0..2.0f64],
            a in -500.0..500.0f64, t in 0.001..0.2f64,
            paper in any::<bool>(),
        ) {
            let model = if paper { MotionModel::Paper } else { MotionModel::Ctra };
            let s = State::new(x, y, v, psi, omega, a);
            let ja = jacobian(&s, t, model);
            let jn = numeric_jacobian(&s, t, model);
            for r in 0..6 {
                for c in 0..6 {
                    let tol = 1e-5 * (1.0 + ja[(r, c)].abs()) + 1e-4;
                    prop_assert!((ja[(r, c)] - jn[(r, c)]).abs() < tol,
                        "J[{r},{c}] analytic {} numeric {}", ja[(r, c)], jn[(r, c)]);
                }
            }
        }

        #[test]
        fn covariance_stays_symmetric_psd(seed in any::<u64>()) {
            use rand::{Rng, SeedableRng};
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let mut f = Ctra::new(State::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0), 0.0, MotionModel::Ctra, noise());
            let mut t = 0.0;
            for _ in 0..2000 {
                t += rng.gen_range(0.0..0.1);
                f.predict(t);
                let (u, mask) = random_measurement(&mut rng);
                prop_assert!(f.update(&u, &mask).is_ok());
                let p = f.p;
                prop_assert!((p - p.transpose()).abs().max() <= 1e-9 * (1.0 + p.abs().max()));
                let eig = p.symmetric_eigenvalues();
                prop_assert!(eig.min() >= -1e-9 * (1.0 + p.abs().max()), "eigenvalues {eig}");
                prop_assert!(f.s.iter().all(|v| v.is_finite()));
            }
        }

        #[test]
        fn a_position_s_two_integrals_are_those_of_the_full_set(
            psi in -4.0f64..4.0,
            omega in prop_oneof![-2.0f64..2.0, -1e-3f64..1e-3],
            t in 0.0f64..0.3,
        ) {
            // `position_at` takes n = 0, 1 alone (closed form or series, as |ωT| says):
            // the same bits as the full set the prediction uses.
            let (sp, cp) = psi.sin_cos();
            let two = TurnIntegrals::with_trig::<2>(psi, sp, cp, omega, t);
            let three = TurnIntegrals::with_trig::<3>(psi, sp, cp, omega, t);
            for n in 0..2 {
                prop_assert_eq!(two.c[n].to_bits(), three.c[n].to_bits());
                prop_assert_eq!(two.s[n].to_bits(), three.s[n].to_bits());
            }
        }

        #[test]
        fn structured_algebra_matches_dense_products(seed in any::<u64>()) {
            // The sparse F P Fᵀ is bit for bit the dense product; the masked update
            // agrees with nalgebra's Cholesky and three 6×6 products to rounding.
            use rand::{Rng, SeedableRng};
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let mut f = Ctra::new(State::new(100.0, -50.0, 300.0, 0.4, 0.05, 20.0), 0.0, MotionModel::Ctra, noise());
            let mut t = 0.0;
            for _ in 0..200 {
                t += rng.gen_range(0.001..0.2);
                let ti = f.integrals::<3>(t - f.t_s);
                let jac = jacobian_with(&f.s, &ti, t - f.t_s, f.model);
                let dense = jac * f.p * jac.transpose();
                let sparse = propagate(&f.p, &jac);
                prop_assert!(dense.iter().zip(sparse.iter()).all(|(a, b)| a == b));
                f.predict(t);
                let (u, mask) = random_measurement(&mut rng);
                let mut g = f.clone();
                prop_assert!(f.update(&u, &mask).is_ok());
                prop_assert!(update_dense(&mut g, &u, &mask).is_ok());
                let scale = 1.0 + g.p.abs().max();
                prop_assert!((f.p - g.p).abs().max() <= 1e-9 * scale, "{} vs {}", f.p, g.p);
                prop_assert!((f.s - g.s).abs().max() <= 1e-9 * (1.0 + g.s.abs().max()));
            }
        }
    }

    /// The update as it was written before [`Ctra::update`]: nalgebra's Cholesky and the
    /// Joseph form as three dense 6×6 products; the reference the update is tested against.
    fn update_dense(f: &mut Ctra, u: &State, mask: &Mask) -> Result<(), NotPositiveDefinite> {
        // H = rows of I selected by the mask. Working with full 6×6 matrices keeps every
        // type static: unselected rows of H are zero and their block of S is the identity,
        // which leaves the selected block's inverse untouched. Products with H only select
        // or zero rows and columns, so they are written as such (the results are exactly
        // those of the matrix products).
        let mut r_diag = State::zeros();
        let mut resid = State::zeros();
        let mut s_mat = Mat6::identity();
        let mut hp = Mat6::zeros();
        for i in 0..6 {
            if mask[i] {
                r_diag[i] = f.noise.r[i];
                resid[i] = u[i] - f.s[i];
                hp.set_row(i, &f.p.row(i));
            }
        }
        for i in (0..6).filter(|&i| mask[i]) {
            for j in (0..6).filter(|&j| mask[j]) {
                s_mat[(i, j)] = f.p[(i, j)];
            }
            s_mat[(i, i)] += r_diag[i];
        }
        if mask[IPSI] {
            resid[IPSI] = wrap_angle(resid[IPSI]);
        }
        let chol = nalgebra::Cholesky::new(s_mat).ok_or(NotPositiveDefinite)?;
        // K = P Hᵀ S⁻¹  ⇔  S Kᵀ = H P (S symmetric). The columns of K for unmeasured
        // components are zero, so K H = K.
        let k = chol.solve(&hp).transpose();
        let s_new = f.s + k * resid;
        let ikh = Mat6::identity() - k;
        // K R Kᵀ with R diagonal: scale K's columns.
        let mut kr = k;
        for j in 0..6 {
            kr.column_mut(j).scale_mut(r_diag[j]);
        }
        let p_new = ikh * f.p * ikh.transpose() + kr * k.transpose();
        let p_new = (p_new + p_new.transpose()) * 0.5;
        if !s_new.iter().all(|v| v.is_finite()) || !p_new.iter().all(|v| v.is_finite()) {
            return Err(NotPositiveDefinite);
        }
        f.s = s_new;
        f.s[IPSI] = wrap_angle(f.s[IPSI]);
        f.p = p_new;
        Ok(())
    }

    /// A measurement anywhere in the lab with a random mask that always has x and y.
    fn random_measurement(rng: &mut impl rand::Rng) -> (State, Mask) {
        let u = State::new(
            rng.gen_range(-3000.0..3000.0),
            rng.gen_range(-3000.0..3000.0),
            rng.gen_range(0.0..800.0),
            rng.gen_range(-3.2..3.2),
            rng.gen_range(-1.0..1.0),
            rng.gen_range(-2000.0..2000.0),
        );
        let mut mask: Mask = std::array::from_fn(|_| rng.gen_bool(0.7));
        mask[IX] = true;
        mask[IY] = true;
        (u, mask)
    }

    /// Reference integrals by composite Simpson quadrature.
    fn quadrature(psi: f64, omega: f64, t: f64) -> TurnIntegrals {
        let n = 2000;
        let h = t / n as f64;
        let mut c = [0.0; 3];
        let mut s = [0.0; 3];
        for k in 0..=n {
            let tau = k as f64 * h;
            let w = if k == 0 || k == n {
                1.0
            } else if k % 2 == 1 {
                4.0
            } else {
                2.0
            };
            let (sn, cs) = (psi + omega * tau).sin_cos();
            for m in 0..3 {
                c[m] += w * tau.powi(m as i32) * cs * h / 3.0;
                s[m] += w * tau.powi(m as i32) * sn * h / 3.0;
            }
        }
        TurnIntegrals { c, s }
    }

    #[test]
    fn series_and_closed_forms_agree_at_the_switch() {
        // At |ωT| = 1e-3 the closed forms of C2 and S2 lose about 1e-7 of their natural
        // scale T^(n+1) to cancellation (each divides a difference by ω), while the series
        // is exact to ~1e-14. The switch is continuous to well within that.
        for &psi in &[0.0, 0.7, -2.5, 3.1] {
            for &t in &[0.01, 0.037, 0.2] {
                for omega in [SERIES_LIMIT / t, -SERIES_LIMIT / t] {
                    let a = TurnIntegrals::closed(psi, omega, t);
                    let b = TurnIntegrals::series(psi, omega, t);
                    let q = quadrature(psi, omega, t);
                    for n in 0..3 {
                        let scale = t.powi(n as i32 + 1);
                        assert!(
                            (a.c[n] - b.c[n]).abs() / scale < 1e-6,
                            "C{n} psi {psi} t {t}"
                        );
                        assert!(
                            (a.s[n] - b.s[n]).abs() / scale < 1e-6,
                            "S{n} psi {psi} t {t}"
                        );
                        assert!((b.c[n] - q.c[n]).abs() / scale < 1e-10, "series C{n}");
                        assert!((b.s[n] - q.s[n]).abs() / scale < 1e-10, "series S{n}");
                    }
                }
            }
        }
    }

    #[test]
    fn closed_forms_match_quadrature_for_real_turns() {
        for &(psi, omega, t) in &[(0.3, 1.5, 0.2), (-1.0, -0.8, 0.05), (2.0, 0.1, 0.1)] {
            let a = TurnIntegrals::new(psi, omega, t);
            let q = quadrature(psi, omega, t);
            for n in 0..3 {
                let scale = t.powi(n as i32 + 1);
                assert!((a.c[n] - q.c[n]).abs() / scale < 1e-8);
                assert!((a.s[n] - q.s[n]).abs() / scale < 1e-8);
            }
        }
    }

    #[test]
    fn straight_motion_with_acceleration() {
        let s = State::new(0.0, 0.0, 100.0, 0.0, 0.0, 200.0);
        let n = motion(&s, 0.5, MotionModel::Ctra);
        assert_relative_eq!(n[IX], 100.0 * 0.5 + 0.5 * 200.0 * 0.25, epsilon = 1e-9);
        assert_relative_eq!(n[IY], 0.0, epsilon = 1e-9);
        assert_relative_eq!(n[IV], 200.0, epsilon = 1e-9);
        let p = motion(&s, 0.5, MotionModel::Paper);
        assert_relative_eq!(p[IX], 50.0, epsilon = 1e-9);
    }

    #[test]
    fn quarter_turn_lands_on_the_circle() {
        use std::f64::consts::FRAC_PI_2;
        // v = 100 mm/s, ω = π/2 rad/s for 1 s: a quarter circle of radius 200/π.
        let s = State::new(0.0, 0.0, 100.0, 0.0, FRAC_PI_2, 0.0);
        let n = motion(&s, 1.0, MotionModel::Ctra);
        let r = 100.0 / FRAC_PI_2;
        assert_relative_eq!(n[IX], r, epsilon = 1e-9);
        assert_relative_eq!(n[IY], r, epsilon = 1e-9);
        assert_relative_eq!(n[IPSI], FRAC_PI_2, epsilon = 1e-12);
    }

    #[test]
    fn wrap_angle_range() {
        use std::f64::consts::PI;
        // The float just below −π: a + π is one ulp below 0, where rem_euclid rounds up
        // to exactly 2π, the case the guard turns back into −π.
        let below = f64::from_bits((-PI).to_bits() + 1);
        assert!(below < -PI);
        assert_eq!(wrap_angle(below), -PI);
        for a in [-10.0, below, -PI, -1e-18, 0.0, PI, 3.0 * PI, 7.0] {
            let w = wrap_angle(a);
            assert!((-PI..PI).contains(&w), "{a} -> {w}");
            assert_relative_eq!(
                (a - w)
                    .rem_euclid(2.0 * PI)
                    .min((w - a).rem_euclid(2.0 * PI)),
                0.0,
                epsilon = 1e-9
            );
        }
    }

    #[test]
    fn update_pulls_towards_measurement_and_wraps_psi() {
        let mut f = Ctra::new(
            State::new(0.0, 0.0, 0.0, 3.0, 0.0, 0.0),
            0.0,
            MotionModel::Ctra,
            noise(),
        );
        let u = State::new(100.0, -50.0, 0.0, -3.0, 0.0, 0.0);
        f.update(&u, &[true, true, false, true, false, false])
            .expect("pd");
        assert!(f.s[IX] > 90.0 && f.s[IY] < -45.0);
        // -3.0 is 0.283 rad from 3.0 across ±π: the course must move the short way.
        assert!(f.s[IPSI] > 3.0 || f.s[IPSI] < -3.0, "psi {}", f.s[IPSI]);
    }

    /// A filter's run on a short track turned by `theta` (rad) about the origin, turned
    /// back: four x, y fixes from a first fix without a course, a moving §5 measurement
    /// (course 0.3 rad before the turn), and two fixes more.
    fn turned_run(theta: f64, unknown: bool) -> (Vec<[f64; 2]>, Ctra) {
        let (s, c) = theta.sin_cos();
        let turn = |x: f64, y: f64| (c * x - s * y, s * x + c * y);
        let back = |x: f64, y: f64| [c * x + s * y, -s * x + c * y];
        let fixes = [
            (1000.0, -20.0),
            (1004.0, 9.0),
            (991.0, 3.0),
            (1012.0, -7.0),
            (1019.0, 2.0),
            (1027.0, 6.0),
            (1035.0, 10.0),
        ];
        let (x0, y0) = turn(fixes[0].0, fixes[0].1);
        let mut f = Ctra::new(
            State::new(x0, y0, 0.0, 0.0, 0.0, 0.0),
            0.0,
            MotionModel::Ctra,
            noise(),
        );
        if unknown {
            f = f.course_unknown();
        }
        let mut track = Vec::new();
        for (k, &(x, y)) in fixes.iter().enumerate() {
            let (x, y) = turn(x, y);
            f.predict(k as f64 * 0.037);
            let (u, mask) = if k == 4 {
                let u = State::new(x, y, 200.0, wrap_angle(0.3 + theta), 0.0, 0.0);
                (u, [true; 6])
            } else {
                (State::new(x, y, 0.0, 0.0, 0.0, 0.0), MASK_XY)
            };
            assert_eq!(f.course_known(), !unknown || k > 4, "fix {k}");
            f.update(&u, &mask).expect("pd");
            track.push(back(f.s[IX], f.s[IY]));
            let p = f.position_at(k as f64 * 0.037 + 0.02);
            track.push(back(p[0], p[1]));
        }
        (track, f)
    }

    /// Without a course (`ekf.init_course = "unknown"`) a turned track gives the turned
    /// filter, and the first course measured is the posterior's; SPEC's ψ = 0 filters the
    /// same track another way once turned, and keeps a share of its 0 in the course.
    #[test]
    fn without_a_course_a_turned_track_gives_the_turned_filter() {
        let apart = |a: &[[f64; 2]], b: &[[f64; 2]]| {
            a.iter()
                .zip(b)
                .map(|(p, q)| (p[0] - q[0]).hypot(p[1] - q[1]))
                .fold(0.0, f64::max)
        };
        let (plain, f) = turned_run(0.0, true);
        assert!(f.course_known());
        for theta in [0.65, -2.0, std::f64::consts::PI] {
            let (turned, g) = turned_run(theta, true);
            assert!(apart(&plain, &turned) < 1e-9, "{theta}");
            assert_relative_eq!(wrap_angle(g.s[IPSI] - theta), f.s[IPSI], epsilon = 1e-12);
            let (spec_plain, _) = turned_run(0.0, false);
            let (spec_turned, _) = turned_run(theta, false);
            assert!(apart(&spec_plain, &spec_turned) > 0.1, "{theta}");
        }
        // The first course measured is the posterior's (to the rounding of its wrap);
        // SPEC's prior of 0 keeps its share R/(P + R) of the innovation's 0.3 rad.
        let first = |unknown: bool| {
            let mut g = Ctra::new(
                State::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
                0.0,
                MotionModel::Ctra,
                noise(),
            );
            if unknown {
                g = g.course_unknown();
            }
            g.update(&State::new(0.0, 0.0, 200.0, 0.3, 0.0, 0.0), &[true; 6])
                .expect("pd");
            g.s[IPSI]
        };
        assert_relative_eq!(first(true), 0.3, epsilon = 1e-15);
        let (p0, r) = (noise().p0[IPSI], noise().r[IPSI]);
        assert_relative_eq!(first(false), 0.3 * p0 / (p0 + r), epsilon = 1e-12);
        assert!(0.3 - first(false) > 1e-7);
    }

    #[test]
    fn masked_components_are_not_measured() {
        let mut f = Ctra::new(
            State::new(0.0, 0.0, 50.0, 0.0, 0.0, 0.0),
            0.0,
            MotionModel::Ctra,
            noise(),
        );
        let u = State::new(10.0, 10.0, 999.0, 1.0, 1.0, 999.0);
        f.update(&u, &MASK_XY).expect("pd");
        // P0 is diagonal, so unmeasured components get no gain.
        assert_relative_eq!(f.s[IV], 50.0, epsilon = 1e-9);
        assert_relative_eq!(f.s[IPSI], 0.0, epsilon = 1e-12);
    }

    #[test]
    fn noise_readings() {
        let mut cfg = EkfConfig::default();
        let n = Noise::from_config(&cfg);
        assert_eq!(n.q, [0.0625, 0.0625, 1.44e-4, 9e-6, 9e-4, 0.25]);
        cfg.noise_order = crate::config::NoiseOrder::Notebook;
        cfg.rate_scale = 1000.0;
        let n = Noise::from_config(&cfg);
        assert_relative_eq!(n.q[IV], 9e-6 * 1e6);
        assert_relative_eq!(n.q[IPSI], 1.44e-4);
        assert_relative_eq!(n.r[IA], 0.09 * 1e6);
        assert_relative_eq!(n.p0[IV], 1000.0 * 1e6);
    }

    #[test]
    fn position_at_clamps_horizon() {
        let f = Ctra::new(
            State::new(0.0, 0.0, 100.0, 0.0, 0.0, 0.0),
            1.0,
            MotionModel::Ctra,
            noise(),
        );
        assert_relative_eq!(f.position_at(1.1)[0], 10.0, epsilon = 1e-9);
        assert_relative_eq!(f.position_at(5.0)[0], 20.0, epsilon = 1e-9);
        assert_relative_eq!(f.position_at(0.5)[0], 0.0, epsilon = 1e-9);
    }
}

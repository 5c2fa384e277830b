//! Positions from ranges: Gauss–Newton least-squares multilateration in the plane at a
//! known tag height, as a UWB tag's firmware computes it (used by the simulator and the
//! range importer).

use crate::types::{p2, P2};

/// An anchor position (mm), world frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Anchor {
    /// x (mm).
    pub x: f64,
    /// y (mm).
    pub y: f64,
    /// z (mm).
    pub z: f64,
}

/// A multilateration fix.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fix {
    /// Position (mm).
    pub p_mm: P2,
    /// RMS range residual (mm): the fix's quality figure (lower is better).
    pub rms_residual_mm: f64,
    /// Ranges used.
    pub n_used: usize,
}

/// Solves for the planar position of a tag at height `tag_z_mm` from `(anchor, range_mm)`
/// pairs, starting at `start`. Needs at least three ranges; returns `None` when the
/// geometry is degenerate or the iteration does not converge to a finite point.
pub fn solve(ranges: &[(Anchor, f64)], tag_z_mm: f64, start: P2) -> Option<Fix> {
    if ranges.len() < 3 {
        return None;
    }
    let mut p = start;
    for _ in 0..20 {
        // Normal equations of the linearised ranges: (JᵀJ) δ = Jᵀ r.
        let (mut a11, mut a12, mut a22, mut b1, mut b2) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for &(a, r) in ranges {
            let d = p2(p.x - a.x, p.y - a.y);
            let dz = tag_z_mm - a.z;
            let pred = (d.norm_squared() + dz * dz).sqrt().max(1e-6);
            let (jx, jy) = (d.x / pred, d.y / pred);
            let res = r - pred;
            a11 += jx * jx;
            a12 += jx * jy;
            a22 += jy * jy;
            b1 += jx * res;
            b2 += jy * res;
        }
        let det = a11 * a22 - a12 * a12;
        if det.abs() < 1e-9 {
            return None;
        }
        let step = p2((a22 * b1 - a12 * b2) / det, (a11 * b2 - a12 * b1) / det);
        p += step;
        if !p.iter().all(|v| v.is_finite()) {
            return None;
        }
        if step.norm() < 1e-3 {
            break;
        }
    }
    let ss: f64 = ranges
        .iter()
        .map(|&(a, r)| {
            let dz = tag_z_mm - a.z;
            let pred = ((p.x - a.x).powi(2) + (p.y - a.y).powi(2) + dz * dz).sqrt();
            (r - pred).powi(2)
        })
        .sum();
    Some(Fix {
        p_mm: p,
        rms_residual_mm: (ss / ranges.len() as f64).sqrt(),
        n_used: ranges.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn anchors() -> Vec<Anchor> {
        [(3000.0, 0.0), (3000.0, 3000.0), (0.0, 3000.0), (0.0, 0.0)]
            .iter()
            .map(|&(x, y)| Anchor { x, y, z: 1000.0 })
            .collect()
    }

    #[test]
    fn exact_ranges_give_the_position() {
        let truth = p2(1234.0, 567.0);
        let r: Vec<_> = anchors()
            .into_iter()
            .map(|a| {
                (
                    a,
                    ((truth.x - a.x).powi(2) + (truth.y - a.y).powi(2) + 400.0f64.powi(2)).sqrt(),
                )
            })
            .collect();
        let f = solve(&r, 1400.0, p2(1500.0, 1500.0)).expect("fix");
        assert!((f.p_mm - truth).norm() < 1e-3, "{}", f.p_mm);
        assert!(f.rms_residual_mm < 1e-3);
        assert!(solve(&r[..2], 1400.0, p2(0.0, 0.0)).is_none());
    }
}

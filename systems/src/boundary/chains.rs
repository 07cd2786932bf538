//! Walls that continue each other at a small angle (a curve given as a polyline: a bump, a
//! cylinder, a beach's toe) laid out as one line by arc length. Rounding each chord to a whole
//! number of spacings leaves a curve whose chords are 1.4 dx long with one particle per chord,
//! 1.4 dx apart, and the fluid creeps through: measured, mDBC walls on the sloped tank's bump
//! at dx = 1.4 cm let 3 particles past the wall line. Along the chain the spacing stays
//! within a rounding of dx whatever the chords.

use crate::boundary::walls::Segment;
use std::ops::Range;

/// The largest turn between joined segments that still continues a chain: a curve's chords
/// turn by a few degrees (16 chords on a half circle: 11.25), a corner by 30 or more, and a
/// corner keeps its own layout.
pub const SMOOTH_TURN_DEG: f64 = 20.0;

/// Runs of consecutive segments in `walls`, each segment joined to the one before it (its `a`
/// within `tol` of that one's `b`) at a turn below [`SMOOTH_TURN_DEG`]. Every segment is in
/// exactly one run, in order; a run can wrap past the end of the list (a closed loop listed
/// from its middle), and a closed loop of small turns is one run of every segment.
pub fn smooth_chains(walls: &[Segment], tol: f64) -> Vec<Range<usize>> {
    let n = walls.len();
    let starts: Vec<usize> = (0..n).filter(|&k| !continues(walls, k, tol)).collect();
    if starts.is_empty() {
        // A closed loop of small turns (or nothing).
        return std::iter::once(0..n).filter(|r| !r.is_empty()).collect();
    }
    starts
        .iter()
        .enumerate()
        .map(|(i, &k)| {
            let next = starts.get(i + 1).copied().unwrap_or(starts[0] + n);
            k..next
        })
        .collect()
}

/// Whether segment `k` continues the one before it in the list (cyclically): joined within
/// `tol` at a turn below [`SMOOTH_TURN_DEG`].
pub fn continues(walls: &[Segment], k: usize, tol: f64) -> bool {
    let n = walls.len();
    if n < 2 {
        return false;
    }
    let (p, s) = (&walls[(k + n - 1) % n], &walls[k]);
    if (p.b - s.a).length() >= tol {
        return false;
    }
    let (u, v) = (p.b - p.a, s.b - s.a);
    v.perp_dot(u).atan2(u.dot(v)).abs() < SMOOTH_TURN_DEG.to_radians()
}

/// Places along one run of segments (indices taken modulo the list's length).
pub struct Chain<'w> {
    walls: &'w [Segment],
    run: Range<usize>,
    /// Where each segment of the run starts, by arc length from the run's start.
    starts: Vec<f64>,
    length: f64,
}

impl<'w> Chain<'w> {
    pub fn new(walls: &'w [Segment], run: Range<usize>) -> Self {
        let mut starts = Vec::with_capacity(run.len());
        let mut length = 0.0;
        for k in run.clone() {
            starts.push(length);
            length += walls[k % walls.len()].length();
        }
        Chain {
            walls,
            run,
            starts,
            length,
        }
    }

    pub fn length(&self) -> f64 {
        self.length
    }

    /// The first segment of the run.
    pub fn first(&self) -> &'w Segment {
        &self.walls[self.run.start % self.walls.len()]
    }

    /// The segment at arc length `s` from the run's start (the later one at a joint), and
    /// the distance along it.
    pub fn at(&self, s: f64) -> (&'w Segment, f64) {
        let i = self.starts.partition_point(|&c| c <= s).max(1) - 1;
        let seg = &self.walls[(self.run.start + i) % self.walls.len()];
        (seg, s - self.starts[i])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sph_engine::prelude::*;

    fn polyline(pts: &[(f64, f64)]) -> Vec<Segment> {
        pts.windows(2)
            .map(|w| Segment::new(DVec2::from(w[0]), DVec2::from(w[1])))
            .collect()
    }

    /// A floor, a bump of 16 chords turning by 11.25 degrees, a floor again and a wall at 90
    /// degrees: the bump's feet turn by about 84 degrees, so the runs are the floor, the bump,
    /// the floor, the wall. Checked to fail with every turn counted as a corner (19 runs).
    #[test]
    fn a_bump_on_a_floor_is_one_run_between_its_feet() {
        let mut pts = vec![(-1.0, 0.0), (0.0, 0.0)];
        for i in 1..16 {
            let a = std::f64::consts::PI * (1.0 - i as f64 / 16.0);
            pts.push((0.1 + 0.1 * a.cos(), 0.1 * a.sin()));
        }
        pts.extend([(0.2, 0.0), (1.0, 0.0), (1.0, 1.0)]);
        let walls = polyline(&pts);
        let runs = smooth_chains(&walls, 1e-9);
        let lens: Vec<usize> = runs.iter().map(|r| r.len()).collect();
        assert_eq!(lens, vec![1, 16, 1, 1], "{runs:?}");
        let chain = Chain::new(&walls, runs[1].clone());
        // Half way along is the bump's top, (0.1, 0.1), where its ninth chord starts.
        let (seg, along) = chain.at(0.5 * chain.length() + 1e-9);
        assert!((seg.a - DVec2::new(0.1, 0.1)).length() < 1e-12, "{seg:?}");
        assert!((along - 1e-9).abs() < 1e-12);
    }

    /// A closed polygon of small turns listed from its middle is one run, wrapping.
    #[test]
    fn a_closed_loop_is_one_run() {
        let pts: Vec<(f64, f64)> = (0..=24)
            .map(|i| {
                let a = std::f64::consts::TAU * ((i + 7) % 24) as f64 / 24.0;
                (a.cos(), a.sin())
            })
            .collect();
        let walls = polyline(&pts);
        let runs = smooth_chains(&walls, 1e-9);
        assert_eq!(runs.len(), 1);
        assert_eq!(runs[0], 0..24);
    }
}

//! The candidate points of a block's conforming rows (see `Block::conform`): one row at a
//! distance d from every run of walls that continue each other at small turns (a curve given
//! as chords, laid as one line: `sph_systems::boundary::chains`), on its fluid side, spread
//! evenly by arc length about dx apart.
//!
//! A row per chord instead puts one point on each chord's offset at most: on the sloped tank's
//! bump at dx = 1.4 cm (chords of 1.4 dx) 1.5-1.9 dx apart round the curve, and the water above
//! the bump settled 15 % of rho0 g H above hydrostatic (measured, mDBC walls).

use sph_engine::prelude::*;
use sph_systems::boundary::chains::smooth_chains;
use sph_systems::boundary::walls::Segment;

/// The points of the row at distance `d` along each stretch of consecutive oblique segments
/// (`oblique`) of a run of `walls`: the stretch's offset line (each joint mitred), cut into
/// round(length / dx) equal pieces, a point at the middle of each. Only the oblique stretches:
/// along a wall a lattice axis follows (a beach's flat bed before its toe) the lattice stays.
/// `tol`: how near two ends must be to join.
pub fn offset_rows(
    walls: &[Segment],
    d: f64,
    dx: f64,
    tol: f64,
    oblique: impl Fn(&Segment) -> bool,
) -> Vec<DVec2> {
    let mut out = Vec::new();
    for run in smooth_chains(walls, tol) {
        let segs: Vec<&Segment> = run.clone().map(|k| &walls[k % walls.len()]).collect();
        let closed = segs.iter().all(|s| oblique(s))
            && run.len() == walls.len()
            && (segs[segs.len() - 1].b - segs[0].a).length() < tol
            && sph_systems::boundary::chains::continues(walls, run.start, tol);
        if closed {
            out.extend(spread(&offset_line(&segs, d, true), dx));
            continue;
        }
        for stretch in segs.split(|s| !oblique(s)).filter(|s| !s.is_empty()) {
            out.extend(spread(&offset_line(stretch, d, false), dx));
        }
    }
    out
}

/// The run's vertices moved `d` to the fluid side: each end along its segment's normal, each
/// joint along the mean of its two normals, as far as keeps it `d` from both (a mitre).
fn offset_line(segs: &[&Segment], d: f64, closed: bool) -> Vec<DVec2> {
    let mitre = |p: &Segment, s: &Segment| {
        let (n0, n1) = (p.normal(), s.normal());
        let m = (n0 + n1).normalize();
        s.a + m * (d / m.dot(n1))
    };
    let n = segs.len();
    let mut line = Vec::with_capacity(n + 1);
    if closed {
        line.push(mitre(segs[n - 1], segs[0]));
    } else {
        line.push(segs[0].a + segs[0].normal() * d);
    }
    for k in 1..n {
        line.push(mitre(segs[k - 1], segs[k]));
    }
    if closed {
        line.push(line[0]);
    } else {
        line.push(segs[n - 1].b + segs[n - 1].normal() * d);
    }
    line
}

/// Points spread evenly along a polyline by arc length: round(length / dx) of them (one at
/// least), each at the middle of its piece.
fn spread(line: &[DVec2], dx: f64) -> Vec<DVec2> {
    let lengths: Vec<f64> = line.windows(2).map(|w| (w[1] - w[0]).length()).collect();
    let total: f64 = lengths.iter().sum();
    let n = (total / dx).round().max(1.0) as usize;
    let mut out = Vec::with_capacity(n);
    let (mut seg, mut start) = (0, 0.0);
    for m in 0..n {
        let s = (m as f64 + 0.5) / n as f64 * total;
        while seg + 1 < lengths.len() && s > start + lengths[seg] {
            start += lengths[seg];
            seg += 1;
        }
        let t = if lengths[seg] > 0.0 {
            ((s - start) / lengths[seg]).clamp(0.0, 1.0)
        } else {
            0.0
        };
        out.push(line[seg] + (line[seg + 1] - line[seg]) * t);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn polyline(pts: &[DVec2]) -> Vec<Segment> {
        pts.windows(2).map(|w| Segment::new(w[0], w[1])).collect()
    }

    /// One oblique segment: its offset, cut into round(length / dx) pieces (the layout of a
    /// row per segment).
    #[test]
    fn a_straight_wall_gets_its_offset_cut_evenly() {
        let walls = polyline(&[DVec2::new(0.0, 0.0), DVec2::new(3.0, 4.0)]);
        let pts = offset_rows(&walls, 0.5, 1.0, 1e-9, |_| true);
        assert_eq!(pts.len(), 5);
        let n = walls[0].normal();
        for (m, p) in pts.iter().enumerate() {
            let on = DVec2::new(3.0, 4.0) * ((m as f64 + 0.5) / 5.0) + n * 0.5;
            assert!((*p - on).length() < 1e-12, "{p} against {on}");
        }
    }

    /// A flat bed turning into a beach at 4 degrees (one run): the row follows the beach
    /// alone, as a row per segment did; the lattice keeps the bed.
    #[test]
    fn a_beach_toe_keeps_the_bed_to_the_lattice() {
        let toe = DVec2::new(1.0, 0.0);
        let top = toe + DVec2::new(2.0, 2.0 * 4f64.to_radians().tan());
        let walls = polyline(&[DVec2::new(0.0, 0.0), toe, top]);
        let oblique = |s: &Segment| s.normal().x.abs() > 1e-9 && s.normal().y.abs() > 1e-9;
        let row = offset_rows(&walls, 0.05, 0.1, 1e-9, oblique);
        assert_eq!(row.len(), (walls[1].length() / 0.1).round() as usize);
        assert!(row.iter().all(|p| p.x > toe.x - 0.01), "{row:?}");
    }

    /// A half circle of 16 chords, the fluid outside (a bump): the row at d lies at radius
    /// r + d (within the chords' sag) and its points are about dx apart round the longer
    /// offset arc: 1.4 dx apart per chord before. Checked to fail with a row per chord.
    #[test]
    fn a_bump_gets_rows_round_its_offset_arc() {
        let (r, dx) = (0.1, 0.014);
        // Counter-clockwise round the inside of a tank: over the bump from left to right.
        let pts: Vec<DVec2> = (0..=16)
            .map(|i| {
                let a = std::f64::consts::PI * (1.0 - i as f64 / 16.0);
                DVec2::new(0.4 + r * a.cos(), r * a.sin())
            })
            .collect();
        let walls = polyline(&pts);
        for k in 0..3 {
            let d = (k as f64 + 0.5) * dx;
            let row = offset_rows(&walls, d, dx, 1e-12, |_| true);
            let expected = (std::f64::consts::PI * (r + d) / dx).round() as usize;
            assert!(
                row.len().abs_diff(expected) <= 1,
                "row {k}: {} points",
                row.len()
            );
            for p in &row {
                let radius = (*p - DVec2::new(0.4, 0.0)).length();
                assert!(
                    (radius - (r + d)).abs() < 0.02 * r,
                    "row {k}: radius {radius}"
                );
            }
            for w in row.windows(2) {
                let gap = (w[1] - w[0]).length();
                assert!((0.9 * dx..1.1 * dx).contains(&gap), "row {k}: gap {gap}");
            }
        }
    }
}

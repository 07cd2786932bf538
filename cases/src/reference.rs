//! Reference data shipped with the crate (`cases/reference/`, each file with its source in its
//! header), parsed: a fresh clone has everything the validation needs.

/// One point of the Martin & Moyce (1952) surge-front data.
#[derive(Clone, Debug, PartialEq)]
pub struct FrontPoint {
    /// The series, e.g. `n2=2_a2.25in`.
    pub series: String,
    /// n^2: the column's height over its width.
    pub n2: f64,
    /// T = n t sqrt(g / a).
    pub t: f64,
    /// Z = x / a.
    pub z: f64,
}

pub const MARTIN_MOYCE_FRONT: &str = include_str!("../reference/martin_moyce_1952_front.csv");

/// Rows of a reference CSV: comment lines (#) and the header skipped, fields split.
fn rows(text: &str) -> impl Iterator<Item = Vec<&str>> {
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .skip(1)
        .map(|l| l.split(',').map(str::trim).collect())
}

/// The Martin & Moyce front data for columns of height n2 times their width.
pub fn martin_moyce_front(n2: f64) -> Vec<FrontPoint> {
    rows(MARTIN_MOYCE_FRONT)
        .filter_map(|r| {
            Some(FrontPoint {
                series: r.first()?.to_string(),
                n2: r.get(1)?.parse().ok()?,
                t: r.get(3)?.parse().ok()?,
                z: r.get(4)?.parse().ok()?,
            })
        })
        .filter(|p| p.n2 == n2)
        .collect()
}

/// The aspect ratios n^2 (column height / width) Martin & Moyce's front data cover.
pub const MARTIN_MOYCE_N2: [f64; 2] = [1.0, 2.0];

/// The series of the data for a column `height / width` (n^2), if the data have one: an
/// aspect ratio within 1e-6 of one of [`MARTIN_MOYCE_N2`].
pub fn martin_moyce_n2(height_over_width: f64) -> Option<f64> {
    MARTIN_MOYCE_N2
        .into_iter()
        .find(|n2| (height_over_width - n2).abs() < 1e-6)
}

/// Martin & Moyce's Z at T, interpolated linearly through the points of both n^2 = 2 series
/// sorted by T (None outside their range).
pub fn martin_moyce_z(t: f64) -> Option<f64> {
    martin_moyce_z_for(2.0, t)
}

/// Martin & Moyce's Z at T for columns of aspect ratio n2, interpolated linearly through the
/// points of that n^2's series sorted by T (None outside their range or for another n^2).
pub fn martin_moyce_z_for(n2: f64, t: f64) -> Option<f64> {
    let mut pts: Vec<(f64, f64)> = martin_moyce_front(n2).iter().map(|p| (p.t, p.z)).collect();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    pts.windows(2).find_map(|w| {
        let ((t0, z0), (t1, z1)) = (w[0], w[1]);
        (t >= t0 && t <= t1).then(|| z0 + (z1 - z0) * (t - t0) / (t1 - t0))
    })
}

pub const DFG_CYLINDER_2D1: &str = include_str!("../reference/dfg_cylinder_2d1.csv");

/// The DFG benchmark 2D-1's bounds (lower, upper) of `quantity` (`c_d`, `c_l`, `l_a`, `dp`).
pub fn dfg_2d1(quantity: &str) -> Option<(f64, f64)> {
    rows(DFG_CYLINDER_2D1)
        .find(|r| r.first() == Some(&quantity))
        .and_then(|r| Some((r.get(1)?.parse().ok()?, r.get(2)?.parse().ok()?)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_front_data_parse() {
        let d = martin_moyce_front(2.0);
        assert_eq!(d.len(), 25, "two n^2 = 2 series of 10 and 15 points");
        assert!(d.iter().all(|p| p.z >= 1.0 && p.t > 0.0));
        let z = martin_moyce_z(1.77).unwrap();
        // The issue quotes Z of about 2.08 at T = 1.77.
        assert!((z - 2.08).abs() < 0.05, "{z}");
    }
}

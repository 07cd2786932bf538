//! Outputs of the Taylor-Green case, from its log: taylor-green.csv (per logged step: time,
//! kinetic energy and peak speed beside their exact decay) and taylor-green.png (both against
//! time, log scale), and the decay rates fitted over 0 < t <= 1 s (or the run, if shorter).

use super::TaylorGreen;
use crate::case::{Case, Check};
use crate::failure::Failure;
use crate::plot::{self, Axes, Series, SeriesStyle};
use crate::report::{Outputs, RunLog};
use crate::study::Study;
use std::fmt::Write as _;

/// The decay rates are fitted over this window, s (the 0 < t <= 1 s).
const FIT_END: f64 = 1.0;

/// The least-squares decay rate -d ln(f)/dt of the points with 0 < t <= t_end and f > 0.
pub fn decay_rate(series: &[(f64, f64)], t_end: f64) -> Option<f64> {
    let pts: Vec<(f64, f64)> = series
        .iter()
        .filter(|(t, f)| *t > 0.0 && *t <= t_end + 1e-9 && *f > 0.0)
        .map(|&(t, f)| (t, f.ln()))
        .collect();
    if pts.len() < 2 {
        return None;
    }
    let n = pts.len() as f64;
    let mt = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let ml = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = pts.iter().map(|p| (p.0 - mt).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|p| (p.0 - mt) * (p.1 - ml)).sum();
    (sxx > 0.0).then(|| -sxy / sxx)
}

pub(super) fn report_run(run: &RunLog<TaylorGreen>, out: &mut Outputs) -> Result<(), Failure> {
    let p = run.params();
    let ke = run.series("kinetic_energy");
    let peak = run.series("max_speed");
    let Some(&(_, ke0)) = ke.first() else {
        return Err(Failure::other("the log has no kinetic_energy stats"));
    };
    let rate = p.velocity_decay_rate();
    let mut csv =
        String::from("time,kinetic_energy,kinetic_energy_exact,peak_speed,peak_speed_exact\n");
    for (k, &(t, e)) in ke.iter().enumerate() {
        let s = peak.get(k).map_or(f64::NAN, |q| q.1);
        let _ = writeln!(
            csv,
            "{t},{e},{},{s},{}",
            ke0 * (-2.0 * rate * t).exp(),
            p.speed * (-rate * t).exp()
        );
    }
    out.text("taylor-green.csv", &csv)?;
    let t_end = ke.last().map_or(0.0, |q| q.0).min(FIT_END);
    let ke_rate = decay_rate(&ke, t_end);
    let peak_rate = decay_rate(&peak, t_end);
    let show = |name: &str, got: Option<f64>, exact: f64| match got {
        Some(r) => println!(
            "{name} decay rate over 0 < t <= {t_end:.3} s: {r:.4} 1/s, exact {exact:.4} ({:+.2} %)",
            100.0 * (r / exact - 1.0)
        ),
        None => println!("{name} decay rate: too few logged steps to fit"),
    };
    println!(
        "Taylor-Green vortex, Re = {:.0}, {} x {} particles",
        p.reynolds(),
        p.n,
        p.n
    );
    show("kinetic energy", ke_rate, 2.0 * rate);
    show("peak speed", peak_rate, rate);
    if let Some(why) = run.diverged() {
        println!("the run diverged: {why}");
    }
    let norm = |s: &[(f64, f64)], by: f64| s.iter().map(|&(t, f)| (t, f / by)).collect();
    let t_last = ke.last().map_or(0.0, |q| q.0);
    let exact = |r: f64| {
        (0..=100)
            .map(|i| {
                let t = t_last * i as f64 / 100.0;
                (t, (-r * t).exp())
            })
            .collect()
    };
    let series = vec![
        Series {
            name: "kinetic energy / E0".into(),
            points: norm(&ke, ke0),
            style: SeriesStyle::Line,
        },
        Series {
            name: "exp(-16 pi^2 nu t / L^2)".into(),
            points: exact(2.0 * rate),
            style: SeriesStyle::Dashed,
        },
        Series {
            name: "peak speed / U".into(),
            points: norm(&peak, p.speed),
            style: SeriesStyle::Line,
        },
        Series {
            name: "exp(-8 pi^2 nu t / L^2)".into(),
            points: exact(rate),
            style: SeriesStyle::Dashed,
        },
    ];
    let axes = Axes {
        title: format!(
            "Taylor-Green vortex, Re = {:.0}, {} x {}",
            p.reynolds(),
            p.n,
            p.n
        ),
        x_label: "t (s)".into(),
        y_label: "relative to t = 0".into(),
        log_x: false,
        log_y: true,
    };
    plot::line_chart(&out.path("taylor-green.png"), &axes, &series)
        .map_err(|e| Failure::other(format!("taylor-green.png: {e}")))?;
    Ok(())
}

/// `sph validate`: the kinetic energy's decay rate over 0 < t <= 1 s within 5 % of
/// 16 pi^2 nu / L^2 (the bound at 50 x 50); quick: 40 x 40 to 1 s (measured +1.4 %),
/// full: the built-in 50 x 50 to 2 s (+3.7 %).
pub(super) fn validation(quick: bool, study: &Study) -> Result<Vec<Check>, Failure> {
    let mut scene = crate::builtin::<TaylorGreen>();
    if quick {
        scene.case.n = 40;
        scene.t_end = 1.0;
    }
    let run = study.run(&scene, "validate-taylor-green")?.log;
    let exact = 2.0 * run.params().velocity_decay_rate();
    let rate = decay_rate(&run.series("kinetic_energy"), FIT_END).unwrap_or(f64::NAN);
    let err = rate / exact - 1.0;
    Ok(vec![Check {
        case: TaylorGreen::NAME.into(),
        figure: format!(
            "kinetic energy decay rate over 0 < t <= 1 s, {} x {}, relative",
            run.params().n,
            run.params().n
        ),
        reference: format!("16 pi^2 nu = {exact:.4} 1/s"),
        value: err,
        tolerance: "|value| <= 0.05".into(),
        pass: err.abs() <= 0.05 && run.diverged().is_none(),
    }])
}

#[cfg(test)]
mod tests {
    use super::decay_rate;

    /// The fit recovers the rate of an exponential, and leaves out t = 0 and what lies past
    /// the window.
    #[test]
    fn the_fit_recovers_an_exponential_rate() {
        let s: Vec<(f64, f64)> = (0..=40)
            .map(|i| {
                let t = 0.05 * i as f64;
                (t, 3.0 * (-1.58 * t).exp() * if t > 1.0 { 0.5 } else { 1.0 })
            })
            .collect();
        let r = decay_rate(&s, 1.0).unwrap();
        assert!((r - 1.58).abs() < 1e-9, "{r}");
    }
}

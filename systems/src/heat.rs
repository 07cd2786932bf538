//! Heat conduction (paper eq. 21, Brookshaw's Laplacian) and its explicit Euler integration.
//!
//! dT_a/dt = alpha_a * 2 sum_b V_b (T_a - T_b) (x_ab . grad_a W_ab) / r_ab^2
//!         = sum_b w_ab (T_b - T_a),  with w_ab = -2 alpha_a V_b (dW/dr)/r >= 0.
//!
//! Rates are computed for the particles that carry a [`TemperatureRate`] (those whose
//! temperature evolves); boundary particles carry a temperature only and act as neighbours.
//! Where geometric walls make images of the particles, an image carries its source's
//! temperature: no heat flows through such a wall (it is insulated). The weights depend on
//! positions alone, so for particles that never move they are built once.

use crate::images::Image;
use crate::neighbours::{NeighbourPlugin, NeighbourState, Pair};
use crate::pair_sum::{for_each_row, sum_rows, PairSum, Pairs};
use sph_engine::prelude::*;

/// Laplacian weights in compressed rows, for the particles whose temperature evolves.
struct Weights {
    version: u64,
    /// Frame indices of the evolving particles.
    rows: Vec<u32>,
    offsets: Vec<u32>,
    cols: Vec<u32>,
    w: Vec<f64>,
    /// sum_b w_ab of each row: dT_a/dt = sum_b w_ab T_b - diag_a T_a, one operation less per pair.
    diag: Vec<f64>,
    /// Largest sum_b w_ab: explicit Euler keeps the maximum principle for dt <= 1 / this.
    max_diag: f64,
}

/// The heat-flux system of the Forces stage.
pub struct HeatConduction {
    kernel: Kernel,
    weights: Option<Weights>,
    temps: Vec<Temperature>,
    rates: Vec<TemperatureRate>,
}

/// Stability bound of explicit Euler on the current stencil, s (a resource, for reports).
#[derive(Clone, Copy, Debug)]
pub struct HeatStepBound(pub f64);

impl HeatConduction {
    pub fn new(kernel: Kernel) -> Self {
        HeatConduction {
            kernel,
            weights: None,
            temps: Vec::new(),
            rates: Vec::new(),
        }
    }

    fn build_weights(&self, world: &World, ns: &NeighbourState) -> SimResult<Weights> {
        let frame = &ns.frame;
        let evolving = frame.mask::<TemperatureRate>(world);
        let mass = frame.gather(world, Mass(f64::NAN));
        let rho = frame.gather(world, Density(f64::NAN));
        let stencil = Stencil {
            diffusivity: &frame.gather(
                world,
                Thermal {
                    diffusivity: f64::NAN,
                },
            ),
            has_t: &frame.mask::<Temperature>(world),
            vol: &mass
                .iter()
                .zip(&rho)
                .map(|(m, r)| m.0 / r.0)
                .collect::<Vec<_>>(),
            kernel: &self.kernel,
            ids: &frame.ids,
        };
        let mut stencils: Vec<StencilRow> =
            (0..frame.len()).map(|_| StencilRow::default()).collect();
        sum_rows(ns, &evolving, &stencil, &mut stencils);
        let mut w = Weights {
            version: ns.version,
            rows: Vec::new(),
            offsets: vec![0],
            cols: Vec::new(),
            w: Vec::new(),
            diag: Vec::new(),
            max_diag: 0.0,
        };
        for (a, row) in stencils
            .into_iter()
            .enumerate()
            .filter(|&(a, _)| evolving[a])
        {
            if let Some(e) = row.error {
                return Err(e);
            }
            let diag = row.w.iter().fold(0.0, |d, w| d + w);
            w.rows.push(a as u32);
            w.cols.extend(row.cols);
            w.w.extend(row.w);
            w.offsets.push(w.cols.len() as u32);
            w.max_diag = w.max_diag.max(diag);
            w.diag.push(diag);
        }
        Ok(w)
    }
}

/// The Laplacian weights w_ab = -2 alpha_a V_b F_ab of each evolving particle's row: its
/// neighbours with a temperature, then its wall images (an image carries its source's
/// temperature, so no heat flows through the wall).
struct Stencil<'a> {
    diffusivity: &'a [Thermal],
    has_t: &'a [bool],
    /// V = m / rho of every particle.
    vol: &'a [f64],
    ids: &'a [u64],
    kernel: &'a Kernel,
}

/// One row's weights, or why it has none.
#[derive(Default)]
struct StencilRow {
    alpha: f64,
    cols: Vec<u32>,
    w: Vec<f64>,
    error: Option<SimError>,
}

impl StencilRow {
    fn push(&mut self, (b, id): (usize, u64), vol: f64, r: f64, kernel: &Kernel) {
        if self.error.is_some() {
            return;
        }
        if !(vol.is_finite() && vol > 0.0) {
            self.error = Some(SimError::config(
                "mass/density",
                format!(
                    "particle id {id} takes part in heat conduction without a positive volume m/rho"
                ),
            ));
            return;
        }
        self.cols.push(b as u32);
        self.w.push(-2.0 * self.alpha * vol * kernel.f_over_r(r));
    }
}

impl PairSum for Stencil<'_> {
    type Row = StencilRow;
    type Out = StencilRow;
    const PAIRS: Pairs = Pairs::Distances;
    const IMAGES: bool = true;
    fn start(&self, a: usize) -> StencilRow {
        let alpha = self.diffusivity[a].diffusivity;
        let error = (!(alpha.is_finite() && alpha >= 0.0)).then(|| {
            SimError::config(
                "thermal.diffusivity",
                format!(
                    "particle id {} evolves a temperature but has no valid Thermal diffusivity",
                    self.ids[a]
                ),
            )
        });
        StencilRow {
            alpha,
            error,
            ..StencilRow::default()
        }
    }
    fn pair(&self, row: &mut StencilRow, p: &Pair) {
        if self.has_t[p.b] {
            row.push((p.b, self.ids[p.b]), self.vol[p.b], p.r, self.kernel);
        }
    }
    fn image(&self, row: &mut StencilRow, im: &Image) {
        let b = im.b as usize;
        if self.has_t[b] {
            row.push(
                (b, self.ids[b]),
                self.vol[b],
                im.delta.length(),
                self.kernel,
            );
        }
    }
    fn finish(&self, row: StencilRow, out: &mut StencilRow) {
        *out = row;
    }
}

impl System for HeatConduction {
    fn name(&self) -> &str {
        "heat_conduction"
    }

    fn start(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        let ns = res.expect::<NeighbourState>();
        let weights = self.build_weights(world, ns)?;
        let bound = if weights.max_diag > 0.0 {
            1.0 / weights.max_diag
        } else {
            f64::INFINITY
        };
        self.weights = Some(weights);
        res.insert(HeatStepBound(bound));
        let dt = res.expect::<Clock>().dt;
        if dt > bound {
            return Err(SimError::config(
                "dt",
                format!(
                    "time step {dt:e} s is above the stability bound {bound:e} s of the heat stencil \
                     (explicit Euler keeps temperatures bounded only for dt <= 1/max_a sum_b w_ab)"
                ),
            ));
        }
        Ok(())
    }

    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        let ns = res.expect::<NeighbourState>();
        if self
            .weights
            .as_ref()
            .is_none_or(|w| w.version != ns.version)
        {
            self.weights = Some(self.build_weights(world, ns)?);
        }
        let wts = self.weights.as_ref().expect("built above");
        ns.frame
            .gather_into(world, &mut self.temps, Temperature(0.0));
        let temps = &self.temps;
        let mut row_rates = vec![0.0; wts.rows.len()];
        for_each_row(&mut row_rates, |row, r, _: &mut ()| {
            let ta = temps[wts.rows[row] as usize].0;
            let (s, e) = (wts.offsets[row] as usize, wts.offsets[row + 1] as usize);
            *r = weighted_sum(&wts.cols[s..e], &wts.w[s..e], temps) - wts.diag[row] * ta;
        });
        // Over the particles this process owns (a distributed run's copies may be wrong).
        let owned = ns.frame.owned(world);
        let mine = |i: usize| owned.as_ref().is_none_or(|o| o[i]);
        let max_rate = wts
            .rows
            .iter()
            .zip(&row_rates)
            .filter(|(&i, _)| mine(i as usize))
            .fold(0.0f64, |m, (_, r)| {
                if r.is_nan() || m.is_nan() {
                    f64::NAN
                } else {
                    m.max(r.abs())
                }
            });
        // The particle a NaN rate is first seen at, by id, for the divergence message.
        let nan_at = max_rate.is_nan().then(|| {
            let row = |i: usize| wts.rows.binary_search(&(i as u32)).ok();
            let nan = |i: &usize| mine(*i) && row(*i).is_some_and(|k| row_rates[k].is_nan());
            ns.frame
                .by_id()
                .find(nan)
                .map_or(u64::MAX, |i| ns.frame.id(i))
        });
        self.rates.clear();
        self.rates.resize(ns.frame.len(), TemperatureRate(0.0));
        for (&i, &r) in wts.rows.iter().zip(&row_rates) {
            self.rates[i as usize] = TemperatureRate(r);
        }
        ns.frame.scatter(world, &self.rates);
        res.insert(MaxTemperatureRate {
            rate: max_rate,
            nan_at,
        });
        Ok(())
    }
}

/// sum_b w_b T_b with four partial sums: one running sum is bound by the latency of
/// floating-point addition, four keep the pipeline full. The order is fixed, so the result does
/// not depend on the thread count.
#[inline]
fn weighted_sum(cols: &[u32], w: &[f64], temps: &[Temperature]) -> f64 {
    let mut acc = [0.0f64; 4];
    let mut cc = cols.chunks_exact(4);
    let mut wc = w.chunks_exact(4);
    for (c, w) in (&mut cc).zip(&mut wc) {
        for k in 0..4 {
            acc[k] += w[k] * temps[c[k] as usize].0;
        }
    }
    let mut rest = 0.0;
    for (&c, &w) in cc.remainder().iter().zip(wc.remainder()) {
        rest += w * temps[c as usize].0;
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + rest
}

/// Largest |dT/dt| of the last heat step (NaN if any rate is NaN), degrees C per second.
#[derive(Clone, Copy, Debug)]
pub struct MaxTemperatureRate {
    pub rate: f64,
    /// The id of the particle whose rate is NaN (the smallest such), if one is.
    pub nan_at: Option<u64>,
}

/// Explicit Euler for temperatures: T += dt dT/dt on the particles that carry a rate.
pub struct EulerTemperature;

impl System for EulerTemperature {
    fn name(&self) -> &str {
        "euler_temperature"
    }
    fn neighbourhood(&self, _: &World, _: &Resources) -> Neighbourhood {
        Neighbourhood::Own
    }
    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        let dt = res.expect::<Clock>().dt;
        for (t, r) in world.query_mut::<(&mut Temperature, &TemperatureRate)>() {
            t.0 += dt * r.0;
        }
        Ok(())
    }
}

/// Stops the run at thermal steady state: when max |dT/dt| falls below `tolerance` (degrees
/// C per second). Logs `max_dTdt` in the stats.
pub struct SteadyState {
    pub tolerance: f64,
}

/// When steady state was reached, s.
#[derive(Clone, Copy, Debug)]
pub struct SteadyAt(pub f64);

impl System for SteadyState {
    fn name(&self) -> &str {
        "steady_state"
    }
    fn run(&mut self, _world: &mut World, res: &mut Resources) -> SimResult<()> {
        let (max, nan_at) = res
            .get::<MaxTemperatureRate>()
            .map_or((f64::INFINITY, None), |m| (m.rate, m.nan_at));
        let clock = *res.expect::<Clock>();
        res.expect_mut::<Stats>().set("max_dTdt", max);
        if max.is_nan() {
            return Err(SimError::Diverged {
                step: clock.step,
                time: clock.time,
                particle: nan_at.unwrap_or(u64::MAX),
                reason: "its temperature rate is NaN".into(),
            });
        }
        if max < self.tolerance && !res.contains::<SteadyAt>() {
            res.insert(SteadyAt(clock.time));
            res.expect_mut::<Control>().stop = Some(format!(
                "steady state: max |dT/dt| = {max:.3e} < {} degC/s at t = {:.4} s",
                self.tolerance, clock.time
            ));
        }
        Ok(())
    }
}

/// Heat conduction with explicit Euler, and optionally a steady-state stop.
pub struct HeatPlugin {
    pub kernel: Kernel,
    /// Stop when max |dT/dt| < this (degrees C per second); None runs to the end time.
    pub steady_tolerance: Option<f64>,
}

impl Plugin for HeatPlugin {
    fn name(&self) -> &str {
        "heat_conduction"
    }
    fn requires(&self) -> Vec<Requirement> {
        vec![Requirement::Plugin(NeighbourPlugin::NAME)]
    }
    fn build(&self, sim: &mut Simulation) -> SimResult<()> {
        sim.add_system(Stage::Forces, HeatConduction::new(self.kernel));
        sim.add_system(Stage::Integrate, EulerTemperature);
        if let Some(tol) = self.steady_tolerance {
            sim.add_system(Stage::Diagnostics, SteadyState { tolerance: tol });
        }
        Ok(())
    }
}

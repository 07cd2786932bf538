//! Time-step control (Monaghan; Gomez-Gesteira et al. 2010), as a Diagnostics system.
//!
//! bound = min( min_a sqrt(h / |a_a|), h / (c0 + max_ab |h v_ab . x_ab / (r^2 + eta^2)|) ),
//! and 0.125 h^2 / nu for the viscous term. Adaptive stepping sets dt = cfl * bound for the next
//! step; a fixed step is checked against cfl * bound and the run stops if it is exceeded.

use super::momentum::MaxViscousRate;
use super::params::FluidParams;
use crate::neighbours::NeighbourState;
use sph_engine::prelude::*;
use sph_engine::reduction;

/// The smallest bound met so far and the step at which it was met (for reports).
#[derive(Clone, Copy, Debug)]
pub struct StepBound {
    pub dt_bound: f64,
    pub min_bound: f64,
}

/// The stability bound min(sqrt(h/|a|), h/(c0 + max mu), 0.125 h^2/nu) at the run's start (no
/// CFL factor), s: what a stability study scales its fixed steps by.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StartBound(pub f64);

pub struct TimeStepControl {
    pub cfl: f64,
    /// true: dt = cfl * bound each step; false: dt is fixed and checked.
    pub adaptive: bool,
    /// Upper limit of an adaptive step (the scene's dt).
    pub dt_max: f64,
    /// Whether a fixed step above the bound stops the run.
    pub checked: bool,
}

impl TimeStepControl {
    /// The bound and the particle (frame index) that sets the force bound (the first by id of
    /// those with the largest acceleration, or the first with a NaN one), over the particles
    /// this process owns (all of them in a single process).
    fn bound(&self, world: &World, res: &Resources) -> (f64, usize) {
        let f = res.expect::<FluidParams>();
        let h = res.expect::<Kernel>().h;
        let mu = res.get::<MaxViscousRate>().map_or(0.0, |m| m.0);
        let mut a_max = 0.0f64;
        let mut who = 0usize;
        if let Some(ns) = res.get::<NeighbourState>() {
            let acc = ns.frame.gather(world, Acceleration(DVec2::ZERO));
            let owned = ns.frame.owned(world);
            let owned = |i: usize| owned.as_ref().is_none_or(|o| o[i]);
            for i in ns.frame.by_id().filter(|&i| owned(i)) {
                let m = acc[i].0.length();
                if m > a_max || m.is_nan() {
                    a_max = m;
                    who = i;
                    if m.is_nan() {
                        break;
                    }
                }
            }
        }
        let force = if a_max > 0.0 {
            (h / a_max).sqrt()
        } else {
            f64::INFINITY
        };
        let acoustic = h / (f.sound_speed + mu);
        let viscous = if f.nu > 0.0 {
            0.125 * h * h / f.nu
        } else {
            f64::INFINITY
        };
        (force.min(acoustic).min(viscous), who)
    }
}

impl System for TimeStepControl {
    fn name(&self) -> &str {
        "time_step_control"
    }
    fn start(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        let (b, _) = self.bound(world, res);
        res.insert(StartBound(b));
        let allowed = self.cfl * b;
        if self.adaptive {
            // A run restored from a log keeps the logged step: it was set from the rates of the
            // last force pass, which the log does not hold (the viscous rate).
            if res.expect::<Clock>().step == 0 {
                res.expect_mut::<Clock>().dt = allowed.min(self.dt_max);
            }
        } else if self.checked && res.expect::<Clock>().dt > allowed {
            // Refused before the first step (and before anything is written), like a bad value.
            return Err(SimError::config(
                "dt",
                format!(
                    "the fixed time step {:.3e} s is above the CFL bound {allowed:.3e} s at the start \
                     (CFL {} x min(sqrt(h/|a|), h/(c0 + max mu), 0.125 h^2/nu)); the largest allowed is {allowed:.3e} s",
                    res.expect::<Clock>().dt,
                    self.cfl
                ),
            ));
        }
        Ok(())
    }
    fn on_every_process(&self) -> bool {
        true
    }
    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        let (b, who) = self.bound(world, res);
        let clock = *res.expect::<Clock>();
        let own = self.cfl * b;
        // Distributed: a NaN anywhere stops every process; the bound is the least of theirs
        // (each one's viscous rate is its own particles' largest, so the acoustic bound of the
        // largest is among them).
        let allowed = if reduction::all(res, !own.is_nan()) {
            reduction::min(res, own)
        } else {
            f64::NAN
        };
        let min_bound = res
            .get::<StepBound>()
            .map_or(allowed, |s| s.min_bound.min(allowed));
        res.insert(StepBound {
            dt_bound: allowed,
            min_bound,
        });
        res.expect_mut::<Stats>().set("dt_bound", allowed);
        let id = res
            .get::<NeighbourState>()
            .and_then(|ns| ns.frame.ids.get(who).copied())
            .unwrap_or(u64::MAX);
        if allowed.is_nan() {
            return Err(SimError::Diverged {
                step: clock.step,
                time: clock.time,
                particle: id,
                reason: "its acceleration is NaN".into(),
            });
        }
        if self.adaptive {
            res.expect_mut::<Clock>().dt = allowed.min(self.dt_max);
        } else if self.checked && clock.dt > allowed {
            let ns = res.expect::<NeighbourState>();
            let at = |v: Vec<DVec2>| v.get(who).copied().unwrap_or(DVec2::NAN);
            let x = at(ns.frame.positions.clone());
            let a = at(ns
                .frame
                .gather(world, Acceleration(DVec2::NAN))
                .into_iter()
                .map(|a| a.0)
                .collect());
            return Err(SimError::Diverged {
                step: clock.step,
                time: clock.time,
                particle: id,
                reason: format!(
                    "the fixed time step {:.3e} s is above the CFL bound {allowed:.3e} s \
                     (CFL {} x min(sqrt(h/|a|), h/(c0 + max mu), 0.125 h^2/nu); the particle at \
                     x = ({:.4}, {:.4}) m has |a| = {:.3e} m/s^2); lower dt or use adaptive stepping",
                    clock.dt,
                    self.cfl,
                    x.x,
                    x.y,
                    a.length()
                ),
            });
        }
        Ok(())
    }
}

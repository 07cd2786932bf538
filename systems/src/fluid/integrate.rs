//! The Integrate stage: explicit Euler (the paper's) and a second-order symplectic scheme.

use sph_engine::prelude::*;

/// State at the start of a step, kept by a two-pass integrator between its passes.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepStart {
    pub position: DVec2,
    pub velocity: DVec2,
    pub density: f64,
}

impl Logged for StepStart {
    const NAME: &'static str = "step_start";
    const FIELDS: &'static [&'static str] = &[
        "step_start.position.x",
        "step_start.position.y",
        "step_start.velocity.x",
        "step_start.velocity.y",
        "step_start.density",
    ];
    fn write(&self, out: &mut Vec<f64>) {
        out.extend([
            self.position.x,
            self.position.y,
            self.velocity.x,
            self.velocity.y,
            self.density,
        ]);
    }
    fn read(v: &[f64]) -> Self {
        StepStart {
            position: DVec2::new(v[0], v[1]),
            velocity: DVec2::new(v[2], v[3]),
            density: v[4],
        }
    }
}

/// Explicit Euler: x += dt v, v += dt a, rho += dt drho/dt, all from the state at the step start.
pub struct Euler;

impl System for Euler {
    fn name(&self) -> &str {
        "euler"
    }
    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        let dt = res.expect::<Clock>().dt;
        for (x, v, a, rho, d, _) in world.query_mut::<(
            &mut Position,
            &mut Velocity,
            &Acceleration,
            &mut Density,
            &DensityRate,
            &Fluid,
        )>() {
            x.0 += dt * v.0;
            v.0 += dt * a.0;
            rho.0 += dt * d.0;
        }
        Ok(())
    }
}

/// Symplectic position Verlet (drift-kick-drift, as DualSPHysics' "Symplectic"): two passes per
/// step, second order, and, unlike explicit Euler, it does not amplify the acoustic oscillations
/// of a weakly-compressible fluid (Euler multiplies their amplitude by sqrt(1 + (omega dt)^2)
/// each step).
/// - Pass 0 (from the rates at the step start): x = x_n + dt/2 v_n, v = v_n + dt/2 a_n,
///   rho = rho_n + dt/2 D_n.
/// - Pass 1 (rates at the half step): v_{n+1} = v_n + dt a_{n+1/2},
///   x_{n+1} = x_{n+1/2} + dt/2 v_{n+1}, rho_{n+1} = rho_n + dt D_{n+1/2}.
pub struct Symplectic;

impl System for Symplectic {
    fn name(&self) -> &str {
        "symplectic"
    }
    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        let dt = res.expect::<Clock>().dt;
        let half = 0.5 * dt;
        let pass = res.get::<Substep>().map_or(0, |s| s.index);
        let q = world.query_mut::<(
            &mut Position,
            &mut Velocity,
            &Acceleration,
            &mut Density,
            &DensityRate,
            &mut StepStart,
        )>();
        if pass == 0 {
            for (x, v, a, rho, d, s) in q {
                *s = StepStart {
                    position: x.0,
                    velocity: v.0,
                    density: rho.0,
                };
                x.0 += half * v.0;
                v.0 += half * a.0;
                rho.0 += half * d.0;
            }
        } else {
            for (x, v, a, rho, d, s) in q {
                v.0 = s.velocity + dt * a.0;
                x.0 += half * v.0;
                rho.0 = s.density + dt * d.0;
            }
        }
        Ok(())
    }
}

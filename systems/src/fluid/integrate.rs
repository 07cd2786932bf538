//! The Integrate stage: explicit Euler (the paper's), semi-implicit Euler, and two second-order
//! two-pass schemes: symplectic position Verlet and Monaghan's predictor-corrector (SPHysics').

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

/// One first-order step of every fluid particle: x, v and rho advanced by dt; the position with
/// the velocity at the step start (explicit) or the one just updated (semi-implicit).
fn first_order_step(world: &mut World, dt: f64, semi_implicit: bool) {
    for (x, v, a, rho, d, _) in world.query_mut::<(
        &mut Position,
        &mut Velocity,
        &Acceleration,
        &mut Density,
        &DensityRate,
        &Fluid,
    )>() {
        if semi_implicit {
            v.0 += dt * a.0;
            x.0 += dt * v.0;
        } else {
            x.0 += dt * v.0;
            v.0 += dt * a.0;
        }
        rho.0 += dt * d.0;
    }
}

/// Explicit Euler: x += dt v, v += dt a, rho += dt drho/dt, all from the state at the step start.
pub struct Euler;

impl System for Euler {
    fn name(&self) -> &str {
        "euler"
    }
    fn neighbourhood(&self, _: &World, _: &Resources) -> Neighbourhood {
        Neighbourhood::Own
    }
    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        first_order_step(world, res.expect::<Clock>().dt, false);
        Ok(())
    }
}

/// Semi-implicit (symplectic) Euler, kick then drift: v += dt a, then x += dt v with the new
/// velocity, rho += dt drho/dt. One force evaluation per step, as explicit Euler, but
/// symplectic: it does not amplify the acoustic oscillations, and at a constant step its
/// positions are those of the leapfrog (second order; the velocity it holds is then the one at
/// the half step that follows). For runs to a steady state it reaches the same state as the
/// two-pass scheme below at half the cost.
pub struct SemiImplicitEuler;

impl System for SemiImplicitEuler {
    fn name(&self) -> &str {
        "semi_implicit_euler"
    }
    fn neighbourhood(&self, _: &World, _: &Resources) -> Neighbourhood {
        Neighbourhood::Own
    }
    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        first_order_step(world, res.expect::<Clock>().dt, true);
        Ok(())
    }
}

/// The first pass of both two-pass schemes: keep the state at the step start, then advance x,
/// v and rho by half a step with the rates at the start.
fn half_step<'q>(
    q: hecs::QueryMut<
        'q,
        (
            &mut Position,
            &mut Velocity,
            &Acceleration,
            &mut Density,
            &DensityRate,
            &mut StepStart,
        ),
    >,
    half: f64,
) {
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
    fn neighbourhood(&self, _: &World, _: &Resources) -> Neighbourhood {
        Neighbourhood::Own
    }
    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        two_pass(world, res, LastDrift::FromHalfStep);
        Ok(())
    }
}

/// How a two-pass scheme's second pass moves the particles.
#[derive(Clone, Copy, PartialEq, Eq)]
enum LastDrift {
    /// x_{n+1} = x_{n+1/2} + dt/2 v_{n+1} (symplectic).
    FromHalfStep,
    /// x_{n+1} = x_n + dt v_{n+1/2}, the predicted velocity (predictor-corrector).
    FromStart,
}

/// One pass of a two-pass scheme: the shared half step in pass 0; in pass 1 v and rho from the
/// step's start with the rates at the half step, and the drift `last`.
fn two_pass(world: &mut World, res: &Resources, last: LastDrift) {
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
        half_step(q, half);
        return;
    }
    for (x, v, a, rho, d, s) in q {
        match last {
            LastDrift::FromHalfStep => {
                v.0 = s.velocity + dt * a.0;
                x.0 += half * v.0;
            }
            LastDrift::FromStart => {
                // v holds the predicted half-step velocity: the position's rate.
                x.0 = s.position + dt * v.0;
                v.0 = s.velocity + dt * a.0;
            }
        }
        rho.0 = s.density + dt * d.0;
    }
}

/// The predictor-corrector of Monaghan (1989), as SPHysics: two passes per step, second order.
/// - Predictor (pass 0, rates at the step start): phi_{n+1/2} = phi_n + dt/2 (d phi/dt)_n for
///   x, v and rho.
/// - Corrector (pass 1, rates at the half step): phi_{n+1/2}' = phi_n + dt/2 (d phi/dt)_{n+1/2},
///   then phi_{n+1} = 2 phi_{n+1/2}' - phi_n, that is phi_{n+1} = phi_n + dt (d phi/dt)_{n+1/2};
///   the position's rate at the half step is the predicted velocity v_{n+1/2}.
///
/// It differs from [`Symplectic`] only in the last drift (x_n + dt v_{n+1/2} here, x_{n+1/2} +
/// dt/2 v_{n+1} there), and is not symplectic: over long runs its energy drifts slowly where the
/// symplectic scheme's stays bounded.
pub struct PredictorCorrector;

impl System for PredictorCorrector {
    fn name(&self) -> &str {
        "predictor_corrector"
    }
    fn neighbourhood(&self, _: &World, _: &Resources) -> Neighbourhood {
        Neighbourhood::Own
    }
    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        two_pass(world, res, LastDrift::FromStart);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A particle on a spring, a = -omega^2 x, stepped `steps` times at omega dt = 0.5 by
    /// `integrator`; the largest |E / E0 - 1| of the energy (v^2 + omega^2 x^2) / 2 seen.
    fn spring_energy_drift(integrator: impl System + 'static, steps: usize) -> f64 {
        let omega = 2.0;
        let mut sim = Simulation::new();
        sim.clock_mut().dt = 0.25;
        sim.world.spawn((
            Fluid,
            Position(DVec2::new(1.0, 0.0)),
            Velocity(DVec2::ZERO),
            Acceleration(DVec2::ZERO),
            Density(1000.0),
            DensityRate(0.0),
        ));
        sim.add_system(
            Stage::Forces,
            system("spring", move |world, _| {
                for (x, a) in world.query_mut::<(&Position, &mut Acceleration)>() {
                    a.0 = -omega * omega * x.0;
                }
                Ok(())
            }),
        );
        sim.add_system(Stage::Integrate, integrator);
        let energy = |sim: &Simulation| -> f64 {
            let mut q = sim.world.query::<(&Position, &Velocity)>();
            let (x, v) = q.iter().next().unwrap();
            0.5 * (v.0.length_squared() + omega * omega * x.0.length_squared())
        };
        let e0 = energy(&sim);
        let mut worst = 0.0f64;
        for _ in 0..steps {
            sim.step().unwrap();
            worst = worst.max((energy(&sim) / e0 - 1.0).abs());
        }
        worst
    }

    /// A spring x'' = -omega^2 x from x = 1 at rest, to t = 2 at step `dt` with `integrator`
    /// (two passes per step where it has them): the error in x against cos(omega t).
    fn spring_error(integrator: impl System + 'static, passes: u32, dt: f64) -> f64 {
        let omega = 2.0;
        let mut sim = Simulation::new();
        sim.clock_mut().dt = dt;
        sim.resources.insert(Passes(passes));
        sim.world.spawn((
            Fluid,
            Position(DVec2::new(1.0, 0.0)),
            Velocity(DVec2::ZERO),
            Acceleration(DVec2::ZERO),
            Density(1000.0),
            DensityRate(0.0),
            StepStart::default(),
        ));
        sim.add_system(
            Stage::Forces,
            system("spring", move |world, _| {
                for (x, a) in world.query_mut::<(&Position, &mut Acceleration)>() {
                    a.0 = -omega * omega * x.0;
                }
                Ok(())
            }),
        );
        sim.add_system(Stage::Integrate, integrator);
        let steps = (2.0 / dt).round() as usize;
        for _ in 0..steps {
            sim.step().unwrap();
        }
        let mut q = sim.world.query::<&Position>();
        let x = q.iter().next().unwrap().0.x;
        (x - (omega * sim.clock().time).cos()).abs()
    }

    /// The predictor-corrector is second order: halving the step divides the error at t = 2 by
    /// 4 (3.5 to 4.5 allowed: the next term of the error, relative (omega dt)^2 ~ 4e-4 here, and
    /// rounding are far below); Euler, first order, divides it by about 2. Checked to fail: a
    /// corrector that drifts with v_{n+1} instead of v_{n+1/2} is first order (ratio 2).
    #[test]
    fn the_predictor_corrector_is_second_order() {
        let (e1, e2) = (
            spring_error(PredictorCorrector, 2, 0.01),
            spring_error(PredictorCorrector, 2, 0.005),
        );
        let ratio = e1 / e2;
        assert!(
            (3.5..=4.5).contains(&ratio),
            "PC: {e1:e} / {e2:e} = {ratio}"
        );
        let (e1, e2) = (spring_error(Euler, 1, 0.01), spring_error(Euler, 1, 0.005));
        let ratio = e1 / e2;
        assert!(
            (1.7..=2.3).contains(&ratio),
            "Euler: {e1:e} / {e2:e} = {ratio}"
        );
    }

    /// Semi-implicit Euler is symplectic: it conserves the shadow energy
    /// (v^2 + omega^2 x^2 - omega^2 dt x v) / 2 exactly, so over 1,000 steps at omega dt = 0.5
    /// the energy stays within E0 / (1 + omega dt / 2) and E0 / (1 - omega dt / 2), a third
    /// above E0 at most, and does not grow; explicit Euler multiplies it by 1 + (omega dt)^2
    /// each step (about 1e97 here).
    #[test]
    fn semi_implicit_euler_keeps_a_springs_energy_bounded_where_euler_blows_up() {
        let sie = spring_energy_drift(SemiImplicitEuler, 1000);
        assert!(
            sie <= 1.0 / 3.0 + 1e-9,
            "semi-implicit Euler energy drift {sie}"
        );
        let euler = spring_energy_drift(Euler, 1000);
        assert!(euler > 1e6, "explicit Euler energy drift {euler}");
    }
}

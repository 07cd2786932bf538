//! No-slip walls of fixed ghost particles with extrapolated values (Adami, Hu & Adams 2012,
//! "A generalized wall boundary condition for smoothed particle hydrodynamics", JCP 231).
//!
//! Layers of virtual type II particles on the lattice outside a rectangle, each belonging to one
//! wall with a prescribed wall velocity `v_w` (a moving lid, or zero). Each pass:
//! - BoundaryPre (before continuity): the ghost's `Velocity` is the wall's, v_w: the continuity
//!   equation sees the wall move as it does (with the extrapolated velocity below it would see
//!   a velocity jump of about 2 U at the lid's corners, and the fluid there would be torn apart).
//! - State (after continuity, before the forces): the fluid velocity around the ghost is
//!   Shepard-averaged, v~ = sum_f v_f W_gf / sum_f W_gf, and the ghost takes v_g = 2 v_w - v~, so
//!   that the velocity interpolated half way between ghost and fluid is the wall's: the viscous
//!   term sees no slip against a wall moving at v_w. The ghost pressure is the Shepard average of
//!   the fluid pressures, P_g = sum_f P_f W_gf / sum_f W_gf (no body force in the scenes that use
//!   it; Adami's rho_f g . x_gf term is zero), and its density follows from the equation of
//!   state: the fluid sees a wall with its own pressure (zero normal pressure gradient), which
//!   keeps it out without a repulsive force.
//!
//! A ghost with no fluid neighbour keeps v_w, zero pressure and rho0. With a
//! [`BackgroundPressure`] resource, the ghosts' pressure carries it too (their density is that
//! of the Tait part).

use crate::background_pressure::BackgroundPressure;
use crate::boundary::ghost_lattice::{GhostLattice, LatticeGhost};
use crate::boundary::lennard_jones::{LennardJones, LennardJonesPlugin, Repulsive};
use crate::boundary::mls::{mls_weights, Term};
use crate::fluid::FluidParams;
use crate::images::Image;
use crate::neighbours::{NeighbourPlugin, NeighbourState, Pair};
use crate::pair_sum::{for_each_row, sum_rows, PairSum, Pairs};
use serde::{Deserialize, Serialize};
use sph_engine::prelude::*;

/// Where a ghost takes the fluid's values from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WallExtrapolation {
    /// Adami et al.: the Shepard average of the fluid around the ghost itself. A ghost deeper
    /// than the support minus the first row's distance sees no fluid (it keeps v_w and zero
    /// pressure), and one that sees the first row only takes that row's velocity: the wall's
    /// shear is then not continued into the deep layers.
    Adami,
    /// Marrone et al. (2011), as the mirrored type II walls: the fluid interpolated by
    /// first-order moving least squares at the ghost's mirror image across its wall (across
    /// both, through the corner point, for a corner ghost). v_g = 2 v_w - v(image) continues a
    /// shear flow linearly through the wall at every depth.
    Mirror,
}

/// The prescribed velocity of the wall a ghost belongs to, m/s.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WallVelocity(pub DVec2);
sph_engine::logged_vec2!(WallVelocity, "wall_velocity");

pub struct NoSlipWallPlugin {
    pub lo: DVec2,
    pub hi: DVec2,
    /// Lattice spacing of the ghosts (the fluid's), m.
    pub dx: f64,
    /// Layers per side: they must cover the kernel support.
    pub layers: usize,
    /// Wall velocities: bottom, right, top, left. Corner ghosts belong to the side walls: a lid
    /// that reached over them would drag the fluid in its corner into the side wall.
    pub velocity: [DVec2; 4],
    pub fluid: FluidParams,
    /// A guard against penetration: the first ghost layer (half a spacing outside the walls)
    /// also repels fluid particles with this Lennard-Jones law. With r0 = dx it acts only on a
    /// particle closer than half a spacing to the wall line, i.e. nearer than the lattice puts
    /// the first fluid row. None: pressure alone keeps the fluid in.
    pub repulsion: Option<LennardJones>,
    pub extrapolation: WallExtrapolation,
}

impl NoSlipWallPlugin {
    /// The lattice the ghosts are placed on.
    pub fn lattice(&self) -> GhostLattice {
        GhostLattice {
            lo: self.lo,
            hi: self.hi,
            dx: self.dx,
            layers: self.layers,
        }
    }

    /// (position, wall velocity) of every ghost.
    pub fn ghosts(&self) -> Vec<(DVec2, DVec2)> {
        let lattice = self.lattice();
        // A corner ghost belongs to its side wall.
        let wall = |g: &LatticeGhost| g.beyond_x.or(g.beyond_y).expect("a ghost is beyond a side");
        lattice
            .ghosts()
            .iter()
            .map(|g| (g.position, self.velocity[wall(g) as usize]))
            .collect()
    }
}

impl Plugin for NoSlipWallPlugin {
    fn name(&self) -> &str {
        "no_slip_walls"
    }
    fn requires(&self) -> Vec<Requirement> {
        vec![
            Requirement::Plugin(NeighbourPlugin::NAME),
            Requirement::resource::<FluidParams>(
                "the fluid's parameters (`FluidParams`, from the fluid plugin)",
            ),
        ]
    }
    fn build(&self, sim: &mut Simulation) -> SimResult<()> {
        self.lattice().check("no-slip walls")?;
        sim.registry_mut().register::<WallVelocity>();
        crate::boundary::walls::show_walls(
            sim,
            "walls",
            &crate::boundary::walls::rect_walls(self.lo, self.hi, [true; 4]),
        );
        let rho0 = self.fluid.rho0;
        let first_layer = |p: DVec2| {
            let out = (self.lo - p).max(p - self.hi).max(DVec2::ZERO);
            out.max_element() < self.dx
        };
        for (p, v) in self.ghosts() {
            let e = sim.world.spawn((
                VirtualTypeII,
                Position(p),
                Velocity(v),
                WallVelocity(v),
                Mass(rho0 * self.dx * self.dx),
                Density(rho0),
                Pressure(0.0),
            ));
            if self.repulsion.is_some() && first_layer(p) {
                sim.world.insert_one(e, Repulsive).expect("just spawned");
            }
        }
        if let Some(law) = self.repulsion {
            sim.add_plugin(&LennardJonesPlugin { law })?;
        }
        sim.add_system(Stage::BoundaryPre, PrescribedWallVelocity);
        sim.add_system(
            Stage::State,
            GhostValues {
                lo: self.lo,
                hi: self.hi,
                extrapolation: self.extrapolation,
            },
        );
        Ok(())
    }
}

/// Sets every ghost's velocity to its wall's (BoundaryPre, for the continuity equation).
pub struct PrescribedWallVelocity;

impl System for PrescribedWallVelocity {
    fn name(&self) -> &str {
        "no_slip_wall_velocities"
    }
    fn neighbourhood(&self, _: &World, _: &Resources) -> Neighbourhood {
        Neighbourhood::Own
    }
    fn start(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        self.run(world, res)
    }
    fn run(&mut self, world: &mut World, _res: &mut Resources) -> SimResult<()> {
        for (v, w) in world.query_mut::<(&mut Velocity, &WallVelocity)>() {
            v.0 = w.0;
        }
        Ok(())
    }
}

/// Sets the ghosts' extrapolated velocities, pressures and densities (State).
pub struct GhostValues {
    lo: DVec2,
    hi: DVec2,
    extrapolation: WallExtrapolation,
}

impl GhostValues {
    /// A ghost's mirror image inside the rectangle.
    fn image(&self, x: DVec2) -> DVec2 {
        let mirror = |x: f64, lo: f64, hi: f64| {
            if x < lo {
                2.0 * lo - x
            } else if x > hi {
                2.0 * hi - x
            } else {
                x
            }
        };
        DVec2::new(
            mirror(x.x, self.lo.x, self.hi.x),
            mirror(x.y, self.lo.y, self.hi.y),
        )
    }
}

impl System for GhostValues {
    fn name(&self) -> &str {
        "no_slip_wall_values"
    }
    /// Mirrored ghosts fit the fluid about their images inside the rectangle.
    fn neighbourhood(&self, world: &World, _: &Resources) -> Neighbourhood {
        let beyond = match self.extrapolation {
            WallExtrapolation::Mirror => {
                crate::reach::farthest::<WallVelocity>(world, |x, _| self.image(x))
            }
            _ => 0.0,
        };
        Neighbourhood::Sums { beyond }
    }
    fn start(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        self.run(world, res)
    }
    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        let ns = res.expect::<NeighbourState>();
        let kernel = *res.expect::<Kernel>();
        let f = *res.expect::<FluidParams>();
        let pb = res.get::<BackgroundPressure>().map_or(0.0, |b| b.0);
        let frame = &ns.frame;
        let fluid = crate::open_boundary::fluid_values(frame, world);
        let wall_v = frame.gather(world, WallVelocity(DVec2::NAN));
        let is_ghost = frame.mask::<WallVelocity>(world);
        let mut v = frame.gather(world, Velocity(DVec2::ZERO));
        let mut rho = frame.gather(world, Density(f.rho0));
        let mut p = frame.gather(world, Pressure(0.0));
        // Fluid pressures come from their densities, as the equation of state gives them, so
        // that the result does not depend on whether that system has run yet in this pass;
        // taken once per particle, not once per pair.
        let p_fluid: Vec<f64> = (0..frame.len())
            .map(|b| {
                if fluid[b] {
                    f.pressure_of(rho[b].0, frame.positions[b].y)
                } else {
                    0.0
                }
            })
            .collect();
        // (velocity, pressure) of each ghost: its own sums, in its row's order (in parallel,
        // deterministic).
        let mut values = vec![(DVec2::ZERO, 0.0); frame.len()];
        match self.extrapolation {
            WallExtrapolation::Adami => {
                let sum = AdamiAverage {
                    fluid: &fluid,
                    v: &v,
                    p_fluid: &p_fluid,
                    wall_v: &wall_v,
                    kernel: &kernel,
                };
                sum_rows(ns, &is_ghost, &sum, &mut values);
            }
            WallExtrapolation::Mirror => {
                let mass = frame.gather(world, Mass(0.0));
                for_each_row(&mut values, |g, out, terms: &mut Vec<Term>| {
                    if !is_ghost[g] {
                        return;
                    }
                    let vw = wall_v[g].0;
                    terms.clear();
                    let x = self.image(frame.positions[g]);
                    mls_weights(ns, &kernel, x, (&fluid, &mass, &rho), terms);
                    *out = if terms.is_empty() {
                        (vw, 0.0)
                    } else {
                        let (sv, sp) = terms
                            .iter()
                            .fold((DVec2::ZERO, 0.0), |(sv, sp), &(j, w, _)| {
                                (sv + v[j].0 * w, sp + p_fluid[j] * w)
                            });
                        (2.0 * vw - sv, sp)
                    };
                });
            }
        }
        let ghosts = (0..frame.len()).filter(|&g| is_ghost[g]);
        for (g, (vg, pg)) in ghosts.map(|g| (g, values[g])) {
            v[g] = Velocity(vg);
            p[g] = Pressure(pg + pb);
            rho[g] = Density(f.density_for(pg));
        }
        frame.scatter(world, &v);
        frame.scatter(world, &p);
        frame.scatter(world, &rho);
        Ok(())
    }
}

/// Adami's average of the fluid around a ghost: v_g = 2 v_w - v~, P_g = P~ (Shepard averages
/// over the ghost's fluid neighbours); v_w and zero pressure with no fluid near.
struct AdamiAverage<'a> {
    fluid: &'a [bool],
    v: &'a [Velocity],
    p_fluid: &'a [f64],
    wall_v: &'a [WallVelocity],
    kernel: &'a Kernel,
}

/// sum W v, sum W P and sum W over the fluid, and the ghost's wall velocity.
struct AdamiRow {
    vw: DVec2,
    sv: DVec2,
    sp: f64,
    sw: f64,
}

impl AdamiAverage<'_> {
    #[inline(always)]
    fn add(&self, row: &mut AdamiRow, b: usize, r: f64, v_b: DVec2) {
        if self.fluid[b] {
            let w = self.kernel.w(r);
            row.sv += v_b * w;
            row.sp += self.p_fluid[b] * w;
            row.sw += w;
        }
    }
}

impl PairSum for AdamiAverage<'_> {
    type Row = AdamiRow;
    type Out = (DVec2, f64);
    const PAIRS: Pairs = Pairs::Distances;
    const IMAGES: bool = true;
    fn start(&self, g: usize) -> AdamiRow {
        AdamiRow {
            vw: self.wall_v[g].0,
            sv: DVec2::ZERO,
            sp: 0.0,
            sw: 0.0,
        }
    }
    fn pair(&self, row: &mut AdamiRow, p: &Pair) {
        self.add(row, p.b, p.r, self.v[p.b].0);
    }
    fn image(&self, row: &mut AdamiRow, im: &Image) {
        let b = im.b as usize;
        self.add(row, b, im.delta.length(), im.velocity(self.v[b].0));
    }
    fn finish(&self, row: AdamiRow, out: &mut (DVec2, f64)) {
        *out = if row.sw > 0.0 {
            (2.0 * row.vw - row.sv / row.sw, row.sp / row.sw)
        } else {
            (row.vw, 0.0)
        };
    }
}

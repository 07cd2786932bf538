//! Modified dynamic boundary particles (mDBC; English, Dominguez, Vacondio et al. 2022): the
//! density of each dynamic boundary particle is not evolved by the continuity equation but taken
//! from the fluid at its ghost node, its mirror image across the wall line (through the corner
//! point for a corner particle): a linear fit of the fluid's density about the ghost node,
//! evaluated at the particle, rho_b = rho_g + (x_b - x_g) . grad rho_g (first-order moving least
//! squares here; the paper's corrected kernel sums are another first-order fit of the same
//! data). The wall then carries the fluid's own pressure, continued through it (hydrostatic
//! below still water), instead of the pressure it builds up while fluid presses into it: the
//! fluid rests against the wall line, not a spacing or more off it.
//!
//! Where the fit is singular (too few fluid particles around the ghost node, all on a line) the
//! Shepard average at the ghost node is taken; with no fluid near, rho0. As for the continuity
//! walls, the density never falls below rho0, so that the walls cannot pull fluid.

use crate::boundary::mls::{mls_extrapolation_weights, near_terms, Term};
use crate::boundary::motion::{Motions, PrescribedMotion};
use crate::neighbours::NeighbourState;
use crate::pair_sum::for_each_row;
use sph_engine::prelude::*;

/// Where a modified dynamic boundary particle's ghost node rests (it moves rigidly with the
/// particle's prescribed motion, if any).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GhostNode(pub DVec2);
sph_engine::logged_vec2!(GhostNode, "ghost_node");

/// Sets the density of every particle with a [`GhostNode`] (BoundaryPre, every pass: before the
/// equation of state gives it its pressure).
pub struct GhostNodeDensity {
    pub rho0: f64,
    cache: Candidates,
}

impl GhostNodeDensity {
    pub fn new(rho0: f64) -> Self {
        GhostNodeDensity {
            rho0,
            cache: Candidates::default(),
        }
    }
}

/// The fluid particles within support + skin of each fixed ghost node when the neighbour lists
/// were last built (in the order of their ids), as the wall images keep theirs: until the next rebuild no
/// particle moves more than skin/2, so each pass tests only these instead of a grid query and a
/// sort. Ghost nodes of moving walls are looked up in the grid every pass.
#[derive(Default)]
struct Candidates {
    /// `NeighbourState::builds` they were found at (None: not yet).
    builds: Option<u64>,
    /// Per target (frame order of the targets), its range in `items`; None for a moving one.
    ranges: Vec<Option<std::ops::Range<usize>>>,
    items: Vec<u32>,
}

impl System for GhostNodeDensity {
    fn name(&self) -> &str {
        "ghost_node_density"
    }
    /// The fit about each ghost node, which lies twice the particle's depth into the fluid.
    fn neighbourhood(&self, world: &World, _: &Resources) -> Neighbourhood {
        Neighbourhood::Sums {
            beyond: crate::reach::farthest::<GhostNode>(world, |_, n| n.0),
        }
    }
    fn start(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        self.run(world, res)
    }
    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        let Some(ns) = res.get::<NeighbourState>() else {
            return Ok(());
        };
        let kernel = *res.expect::<Kernel>();
        let rho0 = self.rho0;
        // The walls are where the last pass placed them: at t + dt i / n before pass i of n.
        let clock = *res.expect::<Clock>();
        let (i, n) = res.get::<Substep>().map_or((0, 1), |s| (s.index, s.count));
        let t = clock.time + clock.dt * i as f64 / n as f64;
        let motions = res.get::<Motions>().map(|m| m.0.as_slice()).unwrap_or(&[]);
        let frame = &ns.frame;
        let fluid = crate::open_boundary::fluid_values(frame, world);
        let mass = frame.gather(world, Mass(0.0));
        let mut rho = frame.gather(world, Density(rho0));
        let node = frame.gather(world, GhostNode(DVec2::NAN));
        let moving = frame.gather(
            world,
            PrescribedMotion {
                rest: DVec2::NAN,
                motion: u32::MAX,
            },
        );
        let targets: Vec<usize> = frame
            .mask::<GhostNode>(world)
            .iter()
            .enumerate()
            .filter_map(|(g, &has)| has.then_some(g))
            .collect();
        // Where each target's ghost node is now, and whether it moves.
        let at = |g: usize| -> (DVec2, bool) {
            match motions.get(moving[g].motion as usize) {
                Some(motion) if !motion.is_fixed() => (motion.at(node[g].0, t).0, true),
                _ => (node[g].0, false),
            }
        };
        if self.cache.builds != Some(ns.builds) || self.cache.ranges.len() != targets.len() {
            self.cache = find_candidates(ns, &targets, &fluid, at);
        }
        let cache = &self.cache;
        let r2 = ns.radius * ns.radius;
        // Each particle's fit is its own: in parallel, deterministic.
        let mut values = vec![rho0; targets.len()];
        for_each_row(&mut values, |k, out, terms: &mut Vec<Term>| {
            let g = targets[k];
            let (x_g, _) = at(g);
            terms.clear();
            match &cache.ranges[k] {
                Some(range) => {
                    let x = ns.periodicity.wrap(x_g);
                    for &j in &cache.items[range.clone()] {
                        let d = ns.periodicity.delta(x, frame.positions[j as usize]);
                        if d.length_squared() < r2 {
                            terms.push((j as usize, 0.0, d));
                        }
                    }
                }
                None => near_terms(ns, x_g, &fluid, terms),
            }
            if terms.is_empty() {
                return;
            }
            // The particle as seen from the node (the minimum image where an axis is periodic).
            let d = ns.periodicity.delta(frame.positions[g], x_g);
            mls_extrapolation_weights(&kernel, (x_g, x_g + d), (&mass, &rho), terms);
            let fit: f64 = terms.iter().map(|&(j, w, _)| w * rho[j].0).sum();
            // Never below rho0; a NaN is kept for the divergence check to name.
            *out = if fit < rho0 { rho0 } else { fit };
        });
        for (&g, &r) in targets.iter().zip(&values) {
            rho[g] = Density(r);
        }
        frame.scatter(world, &rho);
        Ok(())
    }
}

/// The candidates of every fixed ghost node, from the lists just built.
fn find_candidates(
    ns: &NeighbourState,
    targets: &[usize],
    fluid: &[bool],
    at: impl Fn(usize) -> (DVec2, bool),
) -> Candidates {
    // A margin of 1e-9 of the radius, so that rounding never drops a candidate.
    let reach2 = ((ns.radius + ns.skin) * (1.0 + 1e-9)).powi(2);
    let mut c = Candidates {
        builds: Some(ns.builds),
        ranges: Vec::with_capacity(targets.len()),
        items: Vec::new(),
    };
    for &g in targets {
        let (x_g, moves) = at(g);
        if moves {
            c.ranges.push(None);
            continue;
        }
        let start = c.items.len();
        let x = ns.periodicity.wrap(x_g);
        ns.grid.for_each_candidate(x, |j| {
            let d = ns.periodicity.delta(x, ns.frame.positions[j as usize]);
            if fluid[j as usize] && d.length_squared() < reach2 {
                c.items.push(j);
            }
        });
        ns.frame.sort_row(&mut c.items[start..]);
        c.ranges.push(Some(start..c.items.len()));
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::neighbours::NeighbourSearch;

    /// Fluid on a jittered lattice filling y > 0 with a linear density field (cubic spline,
    /// h = 1.3 dx); returns the resources (with the neighbour state) and the field.
    fn half_plane() -> (World, Resources, impl Fn(DVec2) -> f64) {
        layer(Kernel::with_support(KernelKind::Cubic, 2.6 * 0.02), 10)
    }

    /// As [`half_plane`], `rows` rows deep, with `kernel`.
    fn layer(kernel: Kernel, rows: usize) -> (World, Resources, impl Fn(DVec2) -> f64) {
        let dx = 0.02;
        let field = |x: DVec2| 1000.0 + 30.0 * x.x - 50.0 * x.y;
        let mut world = World::new();
        let mut seed = 7u64;
        let mut jitter = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.2 * dx
        };
        for i in 0..20 {
            for j in 0..rows {
                let x = DVec2::new((i as f64 + 0.5) * dx, (j as f64 + 0.5) * dx)
                    + DVec2::new(jitter(), jitter());
                world.spawn((
                    Position(x),
                    Fluid,
                    Mass(field(x) * dx * dx),
                    Density(field(x)),
                ));
            }
        }
        let mut res = Resources::default();
        res.insert(Stats::default());
        res.insert(kernel);
        let mut search = NeighbourSearch::new(kernel, true, 0.0);
        search.start(&mut world, &mut res).unwrap();
        (world, res, field)
    }

    /// The weights and the fitted value at `particle` from the node `ghost`.
    fn fit(
        world: &World,
        res: &Resources,
        ghost: DVec2,
        particle: DVec2,
    ) -> (Vec<(usize, f64, DVec2)>, f64) {
        let ns = res.expect::<NeighbourState>();
        let kernel = *res.expect::<Kernel>();
        let fluid = ns.frame.mask::<Fluid>(world);
        let mass = ns.frame.gather(world, Mass(0.0));
        let rho = ns.frame.gather(world, Density(0.0));
        let mut terms = Vec::new();
        near_terms(ns, ghost, &fluid, &mut terms);
        mls_extrapolation_weights(&kernel, (ghost, particle), (&mass, &rho), &mut terms);
        let value = terms.iter().map(|&(j, w, _)| w * rho[j].0).sum();
        (terms, value)
    }

    /// The fit from `ghost` gives the linear `field`'s value at `particle` (to rounding).
    fn assert_continues(
        world: &World,
        res: &Resources,
        field: &impl Fn(DVec2) -> f64,
        ghost: DVec2,
        particle: DVec2,
    ) {
        let (_, value) = fit(world, res, ghost, particle);
        assert!(
            (value - field(particle)).abs() < 1e-9 * field(particle),
            "{ghost:?} -> {particle:?}: {value} against {}",
            field(particle)
        );
    }

    /// The weights are Shepard's: positive, summing to 1.
    fn assert_shepard(terms: &[(usize, f64, DVec2)]) {
        assert!(!terms.is_empty());
        let sum: f64 = terms.iter().map(|t| t.1).sum();
        assert!((sum - 1.0).abs() < 1e-12, "Shepard weights sum to 1: {sum}");
        assert!(terms.iter().all(|t| t.1 > 0.0), "and are all positive");
    }

    /// The fit about a ghost node inside the fluid, evaluated at the boundary particle behind
    /// the wall, continues a linear field exactly (to rounding): that is what lets a wall carry
    /// the hydrostatic pressure of the water above it.
    #[test]
    fn the_fit_continues_a_linear_field_through_the_wall() {
        let (world, res, field) = half_plane();
        for (ghost, particle) in [
            (DVec2::new(0.2, 0.01), DVec2::new(0.2, -0.01)),
            (DVec2::new(0.2, 0.03), DVec2::new(0.2, -0.03)),
            // A corner particle's node, through the corner point (0, 0).
            (DVec2::new(0.01, 0.01), DVec2::new(-0.01, -0.01)),
        ] {
            assert_continues(&world, &res, &field, ghost, particle);
        }
    }

    /// Above the free surface the fluid is on one side of the node only: no extrapolation, the
    /// Shepard average at the node (between the field's values in the support).
    #[test]
    fn above_the_surface_the_node_takes_the_average() {
        let (world, res, field) = half_plane();
        // The top row is at y = 0.19; the node a spacing above it.
        let (terms, value) = fit(&world, &res, DVec2::new(0.2, 0.21), DVec2::new(0.2, 0.25));
        assert_shepard(&terms);
        assert!(
            value > field(DVec2::new(0.2, 0.2)),
            "{value}: not extrapolated"
        );
    }

    /// The Wendland kernel at h = 2 dx (the beach wave's) reaches twice as far: a corner node
    /// half a spacing inside a right-angled fluid edge still extrapolates (kernel sum 0.47),
    /// and the hydrostatic field continues through the wall as with the cubic spline.
    #[test]
    fn the_wider_kernel_still_continues_the_field_at_a_corner() {
        let (world, res, field) = layer(Kernel::with_support(KernelKind::WendlandC2, 0.08), 10);
        for (ghost, particle) in [
            (DVec2::new(0.2, 0.01), DVec2::new(0.2, -0.07)),
            (DVec2::new(0.01, 0.01), DVec2::new(-0.01, -0.01)),
        ] {
            assert_continues(&world, &res, &field, ghost, particle);
        }
    }

    /// Under water one particle deep (a beach's shoreline) the node's support is mostly empty
    /// (kernel sum 0.37 with the Wendland kernel at h = 2 dx), though the determinant's test
    /// passes: no extrapolation, Shepard's average at the node. Extrapolated, the fit's
    /// gradient amplified the fluid's density noise until the wall's density tripled.
    #[test]
    fn under_a_film_the_node_takes_the_average() {
        let (world, res, field) = layer(Kernel::with_support(KernelKind::WendlandC2, 0.08), 1);
        let (terms, value) = fit(&world, &res, DVec2::new(0.2, 0.01), DVec2::new(0.2, -0.01));
        assert_shepard(&terms);
        let (lo, hi) = (field(DVec2::new(0.12, 0.02)), field(DVec2::new(0.28, 0.0)));
        assert!(
            value > lo && value < hi,
            "{value}: within the film's values {lo}..{hi}, not extrapolated"
        );
    }
}

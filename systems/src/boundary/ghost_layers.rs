//! Virtual particles of type II along walls of any shape: `layers` rows of ghosts outside each
//! wall segment, the gaps outside the corners filled, with values imposed or mirrored from the
//! fluid as [`crate::boundary::virtual_type_ii`] gives them on its rectangle.
//!
//! Layout, for segments a -> b with the fluid on the left ([`Segment::normal`] points to it):
//! - Rows: ghost row j at (j + 1/2) dx outside the wall's line, its ghosts at (i + 1/2) step
//!   along it (step = length / round(length / dx)): the lattice of a fluid whose first row lies
//!   dx/2 inside the wall, mirrored. A row ghost's image is its mirror across its wall's line
//!   (near a fluid corner sharper than 90 deg, where that mirror lies beyond the other wall,
//!   reflected back across it too).
//! - Corners where the wall turns towards the fluid (a left turn, by theta; the fluid's angle
//!   there is 180 deg - theta, as in a tank's corner): the rows of the two walls leave a wedge
//!   of angle theta outside the vertex v, filled with ghosts whose image is reflected across
//!   the two walls in turn until it lies in the fluid (at 90 deg: the point reflection
//!   2 v - x). For theta in [60, 120] deg the wedge takes the skewed lattice
//!   v + dx ((a + 1/2) o_1 + (b + 1/2) o_2) (o: the outward normals; a rectangle's corner
//!   lattice at 90 deg, no two points closer than dx in that range); otherwise arcs at radii
//!   r = (j + 1/2) dx, each with ceil(theta r / dx) ghosts evenly spread.
//! - Corners where the wall turns away from the fluid (the top of a step, the apex of a bump):
//!   the rows overlap in the solid; each ghost is kept only where its own wall is the nearest
//!   (the rows split along the solid wedge's bisector).
//!
//! Then, in this order: a ghost nearer to another segment than to its own wall (or vertex) is
//! dropped, and so is one whose signed distance to the walls (positive on the fluid side; at a
//! vertex by the sum of the two normals) exceeds -dx/4; a ghost within dx/2 of an earlier kept
//! ghost of the same chain of joined walls is a repeat and dropped (where rows and corners
//! meet, as under a narrow step). What remains must have no two ghosts within 1e-6 dx of each
//! other (a wall listed twice, walls that overlap): such a layout is refused, naming the
//! position. So along a chain of walls no two ghosts are closer than dx/2; ghosts of walls
//! that are not joined can be closer (a thin plate), but never on the same spot. Distances
//! between ghosts take the minimum image across periodic seams (the [`Periodicity`] resource,
//! if present when the plugin is built); walls are not seen across seams.
//!
//! Every ghost carries the volume it stands for (step dx on a row; dx^2 sin theta on a skewed
//! corner lattice; theta r dx / m on an arc of m), and its mass is rho V.
//!
//! Values: `imposed`, as the rectangle's type II (zero velocity; zero modified pressure or the
//! absolute hydrostatic pressure, and the density of that pressure). `mirrored`: each pass the
//! fluid is interpolated by MLS at the image (the systems of
//! [`crate::boundary::virtual_type_ii`]), P_g = P_i + rho_i g . (x_g - x_i) in the absolute
//! model; a ghost whose image is reflected once takes v_g = -v_i (no slip) or
//! v_g = v_i - 2 (v_i . n) n (free slip, n that wall's normal, logged as [`GhostNormal`]).
//! Reflected across k walls (a right-angled corner's ghost: 2), no slip gives (-1)^k v_i
//! (+v_i at the corner, as the rectangle's) and free slip -v_i (exact at a right angle, an
//! approximation at other angles).

use crate::boundary::motion::{Motion, Motions, MovingOutline, PrescribedMotion};
use crate::boundary::moving_ghosts::MovingImage;
use crate::boundary::virtual_type_ii::{
    imposed_values, install_mirror_ghosts, GhostContinuity, GhostMirror, GhostNormal, GhostValues,
};
use crate::boundary::walls::{Segment, Walls};
use crate::fluid::FluidParams;
use serde::{Deserialize, Serialize};
use sph_engine::cell_grid::{CellGrid, Periodicity};
use sph_engine::prelude::*;

/// How mirrored ghosts continue the fluid's velocity through the wall.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Slip {
    /// v_g = -v_i: zero velocity on the wall.
    #[default]
    NoSlip,
    /// v_g = v_i - 2 (v_i . n) n: zero normal velocity on the wall, the tangential kept.
    FreeSlip,
}

/// What a ghost belongs to: a row of wall `k`, or the corner at the start of wall `k` (where
/// the wall before it ends).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum GhostOwner {
    Wall(usize),
    Corner(usize),
}

/// One ghost of the layout.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LayerGhost {
    pub position: DVec2,
    /// Where the fluid is interpolated for it: the mirror across its wall's line, or the point
    /// reflection through the corner's vertex.
    pub image: DVec2,
    /// How many wall lines the image is reflected across: 1 for a row ghost (2 near a fluid
    /// corner sharper than 90 degrees, where its mirror would lie beyond the other wall), 2
    /// for a right-angled corner's ghost.
    pub reflections: u32,
    /// The volume the ghost stands for, m^2.
    pub volume: f64,
    pub owner: GhostOwner,
    /// The unit normal (towards the fluid) of the wall its image is reflected across, where it
    /// is reflected across one: free slip reflects the velocity across it.
    pub normal: Option<DVec2>,
}

pub struct GhostLayersPlugin {
    /// Wall segments, the fluid on their left; segments where one ends where the next begins
    /// are joined (in any order of the list) and their corner filled.
    pub walls: Vec<Segment>,
    /// The fluid's spacing, m.
    pub dx: f64,
    /// Rows per wall (1 to 8): they must cover the kernel support.
    pub layers: usize,
    pub values: GhostValues,
    /// For mirrored values (imposed ghosts are at rest).
    pub slip: Slip,
    /// For mirrored values: the velocity the ghosts enter continuity with.
    pub continuity: GhostContinuity,
    pub fluid: FluidParams,
    /// How these walls move ([`Motion::Fixed`] for walls at rest): the ghosts and their images
    /// move with them ([`crate::boundary::moving_ghosts`]). A scene with walls of several
    /// motions adds one plugin per motion.
    pub motion: Motion,
}

/// The angles (rad) within which a corner's wedge takes a skewed lattice rather than arcs.
const SKEWED_CORNER: (f64, f64) = (
    60.0 * std::f64::consts::PI / 180.0 - 1e-9,
    120.0 * std::f64::consts::PI / 180.0 + 1e-9,
);

/// A candidate ghost and the distance to its own feature (its wall's line, or its vertex).
struct Candidate {
    ghost: LayerGhost,
    own: f64,
}

impl GhostLayersPlugin {
    fn validate(&self) -> SimResult<()> {
        if !(self.dx > 0.0 && self.dx.is_finite()) {
            return Err(SimError::config(
                "dx",
                format!("must be positive, got {}", self.dx),
            ));
        }
        if self.layers == 0 || self.layers > 8 {
            return Err(SimError::config(
                "layers",
                format!("ghost layers need 1 to 8 rows, got {}", self.layers),
            ));
        }
        if self.walls.is_empty() {
            return Err(SimError::config("walls", "ghost layers need walls"));
        }
        Ok(())
    }

    /// The ghosts, without periodic seams.
    pub fn ghosts(&self) -> SimResult<Vec<LayerGhost>> {
        self.layout(Periodicity::none())
    }

    /// The ghosts, their repeats found by minimum image across the seams of `periodicity`.
    /// Refuses walls that put two ghosts on the same spot.
    pub fn layout(&self, periodicity: Periodicity) -> SimResult<Vec<LayerGhost>> {
        self.validate()?;
        let walls = Walls::new(self.walls.clone())?;
        let segs = &walls.segments;
        let n = segs.len();
        let dx = self.dx;
        let meets = |p: DVec2, q: DVec2| periodicity.delta(p, q).length() < 1e-6 * dx;
        // prev[k]: the wall that ends where wall k begins; next[j] the other way.
        let mut prev = vec![None; n];
        let mut next = vec![None; n];
        for k in 0..n {
            if let Some(j) =
                (0..n).find(|&j| j != k && next[j].is_none() && meets(segs[j].b, segs[k].a))
            {
                prev[k] = Some(j);
                next[j] = Some(k);
            }
        }

        // The corners where the wall turns towards the fluid (by theta, radians).
        let turn = |k: usize| {
            let p = prev[k]?;
            let (tp, tk) = (segs[p].b - segs[p].a, segs[k].b - segs[k].a);
            let theta = tp.perp_dot(tk).atan2(tp.dot(tk));
            (theta > 1e-9).then_some((p, theta))
        };
        let has_corner: Vec<bool> = (0..n).map(|k| turn(k).is_some()).collect();
        // Row k's images are reflected across wall k, then across the walls joined to it at
        // such corners while they are beyond them (a fluid corner sharper than 90 degrees).
        let bounding = |k: usize| {
            let before = prev[k].filter(|_| has_corner[k]);
            let after = next[k].filter(|&m| has_corner[m]);
            [Some(k), before, after]
        };

        let mut cands: Vec<Candidate> = Vec::new();
        for (k, s) in segs.iter().enumerate() {
            let along = (s.b - s.a) / s.length();
            let outward = -s.normal();
            let count = (s.length() / dx).round().max(1.0) as usize;
            let step = s.length() / count as f64;
            for j in 0..self.layers {
                let depth = (j as f64 + 0.5) * dx;
                for i in 0..count {
                    let x = s.a + along * ((i as f64 + 0.5) * step) + outward * depth;
                    let (image, reflections, normal) = reflected(segs, &bounding(k), x);
                    cands.push(Candidate {
                        ghost: LayerGhost {
                            position: x,
                            image,
                            reflections,
                            volume: step * dx,
                            owner: GhostOwner::Wall(k),
                            normal,
                        },
                        own: depth,
                    });
                }
            }
        }
        for k in 0..n {
            // Straight on, or turning away from the fluid: the rows meet or overlap.
            let Some((p, theta)) = turn(k) else { continue };
            let v = segs[k].a;
            let (o1, o2) = (-segs[p].normal(), -segs[k].normal());
            let mut push = |x: DVec2, volume: f64| {
                let (image, reflections, normal) = reflected(segs, &[Some(p), Some(k)], x);
                cands.push(Candidate {
                    ghost: LayerGhost {
                        position: x,
                        image,
                        reflections,
                        volume,
                        owner: GhostOwner::Corner(k),
                        normal,
                    },
                    own: (x - v).length(),
                })
            };
            if (SKEWED_CORNER.0..=SKEWED_CORNER.1).contains(&theta) {
                for a in 0..self.layers {
                    for b in 0..self.layers {
                        let x = v + dx * ((a as f64 + 0.5) * o1 + (b as f64 + 0.5) * o2);
                        push(x, dx * dx * theta.sin());
                    }
                }
            } else {
                for j in 0..self.layers {
                    let r = (j as f64 + 0.5) * dx;
                    // The ring's gap between the two rows' ends is about theta r + dx long:
                    // ceil(theta r / dx) ghosts split it into pieces of dx/2 to dx.
                    let m = (theta * r / dx - 1e-9).ceil() as usize;
                    for q in 0..m {
                        let phi = theta * (q as f64 + 0.5) / m as f64;
                        let x = v + r * DVec2::from_angle(phi).rotate(o1);
                        push(x, theta * r * dx / m as f64);
                    }
                }
            }
        }

        // The chain of joined walls each wall belongs to (a corner: its walls'): ghosts of one
        // chain that meet are repeats, of two chains a coincidence.
        let mut chain: Vec<usize> = (0..n).collect();
        fn root(chain: &mut [usize], mut k: usize) -> usize {
            while chain[k] != k {
                chain[k] = chain[chain[k]];
                k = chain[k];
            }
            k
        }
        for (k, p) in prev.iter().enumerate() {
            if let Some(p) = *p {
                let (a, b) = (root(&mut chain, k), root(&mut chain, p));
                chain[a.max(b)] = a.min(b);
            }
        }
        let chain: Vec<usize> = (0..n).map(|k| root(&mut chain, k)).collect();
        let id = |o: GhostOwner| match o {
            GhostOwner::Wall(k) | GhostOwner::Corner(k) => chain[k],
        };

        // Inside the solid, and nearest to its own feature.
        let mut near = Vec::new();
        let kept: Vec<bool> = cands
            .iter()
            .map(|c| {
                let x = c.ghost.position;
                walls.within(x, c.own + 0.5 * dx, &mut near);
                let (mut best, mut signed) = (f64::INFINITY, 0.0);
                for &k in &near {
                    let d = segs[k].distance(x);
                    if d < best {
                        best = d;
                        signed = signed_side(segs, &prev, &next, k, x);
                    }
                }
                best >= c.own - 1e-9 * dx && signed * best <= -0.25 * dx
            })
            .collect();

        // Repeats, then coincidences.
        let wrapped: Vec<DVec2> = cands
            .iter()
            .map(|c| periodicity.wrap(c.ghost.position))
            .collect();
        let grid = CellGrid::build_periodic(&wrapped, 0.5 * dx, periodicity)
            .map_err(|e| SimError::config("dx", e))?;
        let mut kept = kept;
        for i in 0..cands.len() {
            if !kept[i] {
                continue;
            }
            let fi = id(cands[i].ghost.owner);
            let mut repeat = false;
            grid.for_each_candidate(wrapped[i], |j| {
                let j = j as usize;
                if j < i
                    && kept[j]
                    && id(cands[j].ghost.owner) == fi
                    && periodicity.delta(wrapped[i], wrapped[j]).length() < 0.5 * dx
                {
                    repeat = true;
                }
            });
            if repeat {
                kept[i] = false;
            }
        }
        for i in (0..cands.len()).filter(|&i| kept[i]) {
            let mut other = None;
            grid.for_each_candidate(wrapped[i], |j| {
                let j = j as usize;
                if j != i
                    && kept[j]
                    && other.is_none()
                    && periodicity.delta(wrapped[i], wrapped[j]).length() < 1e-6 * dx
                {
                    other = Some(j);
                }
            });
            if let Some(j) = other {
                let (a, b) = (&cands[i].ghost, &cands[j].ghost);
                return Err(SimError::config(
                    "walls",
                    format!(
                        "ghosts of {:?} and {:?} fall on the same spot {:?}: a wall listed twice, \
                         or walls that overlap",
                        a.owner, b.owner, a.position
                    ),
                ));
            }
        }
        Ok(cands
            .into_iter()
            .zip(kept)
            .filter(|(_, k)| *k)
            .map(|(c, _)| c.ghost)
            .collect())
    }
}

/// `x` reflected across the first of `walls` it lies beyond (the fluid on the other side),
/// then across the others while it lies beyond one of them (not the one just crossed), and
/// the number of reflections. Across the two walls of a right-angled corner: the point
/// reflection through its vertex.
fn reflected(segs: &[Segment], walls: &[Option<usize>], x: DVec2) -> (DVec2, u32, Option<DVec2>) {
    let (mut image, mut count, mut last) = (x, 0, None);
    // Each reflection brings the point round the vertex towards the fluid's side: a wedge of
    // fluid of angle alpha is reached in at most about 180 deg / alpha of them.
    while count < 16 {
        let beyond = walls
            .iter()
            .flatten()
            .copied()
            .find(|&w| Some(w) != last && segs[w].side(image) < 0.0);
        let Some(w) = beyond else { break };
        image = segs[w].mirror(image);
        count += 1;
        last = Some(w);
    }
    let normal = last.filter(|_| count == 1).map(|w| segs[w].normal());
    (image, count, normal)
}

/// The sign of `x`'s side of wall `k` (positive: the fluid's), where the segment is the nearest
/// to it: by the wall's normal beside the segment, by the sum of both walls' normals where the
/// nearest point is a vertex joined to another wall.
fn signed_side(
    segs: &[Segment],
    prev: &[Option<usize>],
    next: &[Option<usize>],
    k: usize,
    x: DVec2,
) -> f64 {
    let s = segs[k];
    let t = s.along(x);
    let joined = if t <= 0.0 {
        prev[k].map(|p| (s.a, segs[p].normal()))
    } else if t >= 1.0 {
        next[k].map(|m| (s.b, segs[m].normal()))
    } else {
        None
    };
    let side = match joined {
        Some((v, other)) => {
            let n = s.normal() + other;
            if n.length() > 1e-9 {
                (x - v).dot(n)
            } else {
                s.side(x)
            }
        }
        None => s.side(x),
    };
    if side > 0.0 {
        1.0
    } else {
        -1.0
    }
}

impl Plugin for GhostLayersPlugin {
    fn name(&self) -> &str {
        "ghost_layers"
    }
    fn requires(&self) -> Vec<Requirement> {
        self.values.requirements()
    }
    fn build(&self, sim: &mut Simulation) -> SimResult<()> {
        let periodicity = sim
            .resources
            .get::<Periodicity>()
            .copied()
            .unwrap_or_default();
        let ghosts = self.layout(periodicity)?;
        self.motion
            .validate()
            .map_err(|(f, m)| SimError::config(format!("motion.{f}"), m))?;
        let motion = (!self.motion.is_fixed()).then(|| Motions::add(sim, self.motion));
        let mirrored = self.values == GhostValues::Mirrored;
        let free_slip = mirrored && self.slip == Slip::FreeSlip;
        if mirrored {
            sim.registry_mut().register::<GhostMirror>();
        }
        if free_slip {
            sim.registry_mut().register::<GhostNormal>();
        }
        let wall_velocity = self.continuity.component(sim).filter(|_| mirrored);
        for line in crate::boundary::walls::show_walls(sim, "walls", &self.walls) {
            if let Some(motion) = motion {
                MovingOutline::add(sim, line, motion)?;
            }
        }
        if motion.is_some() && mirrored {
            crate::boundary::moving_ghosts::install(sim);
        }
        for g in ghosts {
            let (pr, rho) = imposed_values(&self.fluid, g.position);
            let mut b = hecs::EntityBuilder::new();
            b.add(VirtualTypeII)
                .add(Position(g.position))
                .add(Velocity(DVec2::ZERO))
                .add(Mass(rho * g.volume))
                .add(Density(rho))
                .add(Pressure(pr));
            if mirrored {
                // No slip reverses the velocity at each reflection (a right-angled corner's
                // ghost keeps it, as the rectangle's). Free slip reflects it across the wall,
                // or takes -v across several (exact at a right angle: (-v_x, -v_y)).
                let normal = g.normal.filter(|_| free_slip);
                let velocity_sign = match (self.slip, normal) {
                    (_, Some(_)) => 1.0,
                    (Slip::NoSlip, None) if g.reflections % 2 == 0 => 1.0,
                    _ => -1.0,
                };
                b.add(GhostMirror {
                    image: g.image,
                    pressure_sign: 1.0,
                    hydrostatic: 1.0,
                    velocity_sign,
                });
                if let Some(n) = normal {
                    b.add(GhostNormal(n));
                }
                if let Some(w) = wall_velocity {
                    b.add(w);
                }
                if motion.is_some() {
                    b.add(MovingImage {
                        rest_image: g.image,
                        rest_normal: normal.unwrap_or_default(),
                        ..MovingImage::default()
                    });
                }
            }
            if let Some(motion) = motion {
                b.add(PrescribedMotion {
                    rest: g.position,
                    motion,
                });
            }
            sim.world.spawn(b.build());
        }
        if mirrored {
            install_mirror_ghosts(sim);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::boundary::ghost_lattice::{GhostLattice, RectSide};
    use sph_engine::cell_grid::Periodic;

    const DX: f64 = 0.1;

    fn v(x: f64, y: f64) -> DVec2 {
        DVec2::new(x, y)
    }

    fn plugin(walls: Vec<Segment>, layers: usize) -> GhostLayersPlugin {
        GhostLayersPlugin {
            walls,
            dx: DX,
            layers,
            values: GhostValues::Imposed,
            slip: Slip::NoSlip,
            continuity: GhostContinuity::Ghost,
            fluid: FluidParams::default(),
            motion: Motion::Fixed,
        }
    }

    /// The closed polygon through `pts` (counter-clockwise: the fluid inside) as walls.
    fn polygon(pts: &[DVec2]) -> Vec<Segment> {
        (0..pts.len())
            .map(|i| Segment::new(pts[i], pts[(i + 1) % pts.len()]))
            .collect()
    }

    /// Inside the polygon, by ray casting: independent of the layout's own signed distances.
    fn inside(pts: &[DVec2], x: DVec2) -> bool {
        let mut c = false;
        for i in 0..pts.len() {
            let (a, b) = (pts[i], pts[(i + 1) % pts.len()]);
            if (a.y > x.y) != (b.y > x.y) && x.x < a.x + (x.y - a.y) / (b.y - a.y) * (b.x - a.x) {
                c = !c;
            }
        }
        c
    }

    fn clearance(walls: &[Segment], x: DVec2) -> f64 {
        walls
            .iter()
            .map(|s| s.distance(x))
            .fold(f64::INFINITY, f64::min)
    }

    /// What every layout of a closed tank must satisfy: no ghost inside the fluid or within
    /// dx/4 of a wall, no two ghosts closer than dx/2, every image inside the fluid. Returns the
    /// least distance between two ghosts and how far from the nearest ghost a point of the
    /// solid between dx/2 and (layers - 1/2) dx from the walls (the band of the rows' lines) and
    /// within 3 dx of one of `corners` can be.
    fn check(pts: &[DVec2], layers: usize, corners: &[DVec2]) -> (Vec<LayerGhost>, f64, f64) {
        let walls = polygon(pts);
        let ghosts = plugin(walls.clone(), layers).ghosts().unwrap();
        let mut least = f64::INFINITY;
        for (i, g) in ghosts.iter().enumerate() {
            let x = g.position;
            assert!(!inside(pts, x), "a ghost in the fluid at {x:?}");
            assert!(
                clearance(&walls, x) > 0.25 * DX,
                "{x:?} within dx/4 of a wall"
            );
            // (An image may lie on a wall's line: a corner ghost at 60 degrees mirrored once.)
            assert!(
                inside(pts, g.image) || clearance(&walls, g.image) < 1e-9,
                "{x:?} has its image {:?} outside",
                g.image
            );
            for h in &ghosts[i + 1..] {
                least = least.min((x - h.position).length());
            }
        }
        assert!(least >= 0.5 * DX, "two ghosts {least} apart");
        // Covering: sample the solid band near the corners on a grid of dx/10.
        let band = (layers as f64 - 0.5) * DX;
        let mut worst: f64 = 0.0;
        for c in corners {
            for i in -30..=30 {
                for j in -30..=30 {
                    let x = *c + v(i as f64, j as f64) * (0.1 * DX);
                    let c = clearance(&walls, x);
                    if inside(pts, x) || c < 0.5 * DX || c > band {
                        continue;
                    }
                    let nearest = ghosts
                        .iter()
                        .map(|g| (g.position - x).length())
                        .fold(f64::INFINITY, f64::min);
                    worst = worst.max(nearest);
                }
            }
        }
        eprintln!("least {} dx, covering {} dx", least / DX, worst / DX);
        (ghosts, least, worst)
    }

    /// For a tank whose walls lie on the fluid's lattice lines (multiples of dx): every fluid
    /// lattice point within 3 dx of a corner sees, within the support `radius`, ghosts on
    /// exactly the lattice points outside the tank: the support is complete, as in the fluid's
    /// interior, with no point twice.
    fn lattice_complete(pts: &[DVec2], ghosts: &[LayerGhost], corners: &[DVec2], radius: f64) {
        let on_lattice = |i: i64, j: i64| v(i as f64 + 0.5, j as f64 + 0.5) * DX;
        for c in corners {
            let (ci, cj) = ((c.x / DX).round() as i64, (c.y / DX).round() as i64);
            for i in ci - 3..ci + 3 {
                for j in cj - 3..cj + 3 {
                    let x = on_lattice(i, j);
                    if !inside(pts, x) {
                        continue;
                    }
                    let r = (radius / DX).ceil() as i64 + 1;
                    let mut expected = 0;
                    for a in i - r..=i + r {
                        for b in j - r..=j + r {
                            let q = on_lattice(a, b);
                            if (q - x).length() < radius && !inside(pts, q) {
                                expected += 1;
                                assert!(
                                    ghosts.iter().any(|g| (g.position - q).length() < 1e-9),
                                    "no ghost on {q:?}, within the support of {x:?}"
                                );
                            }
                        }
                    }
                    let seen = ghosts
                        .iter()
                        .filter(|g| (g.position - x).length() < radius)
                        .count();
                    assert_eq!(seen, expected, "ghosts near {x:?}");
                }
            }
        }
    }

    #[test]
    fn a_straight_wall_has_its_rows_outside_at_half_spacings() {
        let wall = Segment::new(v(0.0, 0.0), v(1.0, 0.0));
        let ghosts = plugin(vec![wall], 3).ghosts().unwrap();
        assert_eq!(ghosts.len(), 3 * 10);
        for j in 0..3 {
            let row: Vec<&LayerGhost> = ghosts
                .iter()
                .filter(|g| (wall.side(g.position) + (j as f64 + 0.5) * DX).abs() < 1e-12)
                .collect();
            assert_eq!(row.len(), 10, "row {j}");
            for (i, g) in row.iter().enumerate() {
                assert!((g.position.x - (i as f64 + 0.5) * DX).abs() < 1e-12);
                assert_eq!(g.image, v(g.position.x, -g.position.y));
                assert_eq!(g.normal, Some(v(0.0, 1.0)));
                assert!((g.volume - DX * DX).abs() < 1e-15);
            }
        }
    }

    #[test]
    fn a_wall_at_30_degrees_has_its_rows_along_it() {
        let t = DVec2::from_angle(30f64.to_radians());
        let wall = Segment::new(v(0.2, 0.1), v(0.2, 0.1) + t * 1.04);
        let ghosts = plugin(vec![wall], 3).ghosts().unwrap();
        // 1.04 m is 10.4 spacings: 10 ghosts a row, 0.104 m apart.
        assert_eq!(ghosts.len(), 3 * 10);
        let mut depths: Vec<f64> = Vec::new();
        for g in &ghosts {
            let depth = -wall.side(g.position);
            let k = (depth / DX - 0.5).round();
            assert!((0.0..3.0).contains(&k), "{g:?}");
            assert!(
                (depth - (k + 0.5) * DX).abs() < 1e-12,
                "{g:?} at depth {depth}"
            );
            let along = wall.along(g.position) * 1.04 / 0.104;
            assert!((along - along.floor() - 0.5).abs() < 1e-9, "{g:?}");
            assert!((g.image - wall.mirror(g.position)).length() < 1e-12);
            assert!((g.volume - 0.104 * DX).abs() < 1e-12);
            depths.push(depth);
        }
        // The tank with a wall leaning out by 30 degrees from the vertical (the corner at its
        // foot turns by 60 degrees, the one at its top by 120: both skewed lattices).
        let lean = 30f64.to_radians().tan();
        let pts = [v(0.0, 0.0), v(1.0, 0.0), v(1.0 + lean, 1.0), v(0.0, 1.0)];
        let (_, least, worst) = check(&pts, 3, &pts);
        // Measured: least 0.948 dx, covering 0.707 dx (a square lattice's dx / sqrt(2); a
        // missing ghost leaves a hole of about dx).
        assert!(least > 0.5 * DX && worst < 0.8 * DX, "{least} {worst}");
    }

    /// The rectangle's lattice (`GhostLattice`) beyond the three walls of an open tank: the
    /// same points, the same images.
    #[test]
    fn an_open_rectangle_is_the_ghost_lattice() {
        let (lo, hi) = (v(0.0, 0.0), v(1.0, 0.8));
        let walls = crate::boundary::walls::rect_walls(lo, hi, [true, true, false, true]);
        let ghosts = plugin(walls, 3).ghosts().unwrap();
        let lattice = GhostLattice {
            lo,
            hi,
            dx: DX,
            layers: 3,
        };
        let expected: Vec<_> = lattice
            .ghosts()
            .into_iter()
            .filter(|g| g.beyond_y != Some(RectSide::Top))
            .collect();
        assert_eq!(ghosts.len(), expected.len());
        for e in &expected {
            let g = ghosts
                .iter()
                .find(|g| (g.position - e.position).length() < 1e-12)
                .unwrap_or_else(|| panic!("no ghost at {:?}", e.position));
            assert!((g.image - lattice.image(e)).length() < 1e-12, "{g:?}");
            assert!((g.volume - DX * DX).abs() < 1e-15);
        }
    }

    /// An L-shaped tank: five corners of the fluid at 90 degrees and the inner one at 270
    /// (the rows of its two walls overlap in the solid, on the same lattice points: the repeats
    /// are dropped).
    #[test]
    fn an_l_shaped_tank_is_lattice_complete_at_its_corners() {
        let pts = [
            v(0.0, 0.0),
            v(2.0, 0.0),
            v(2.0, 1.0),
            v(1.0, 1.0),
            v(1.0, 2.0),
            v(0.0, 2.0),
        ];
        let (ghosts, least, worst) = check(&pts, 3, &pts);
        assert!(least > 0.999 * DX, "{least}");
        // A square lattice covers to dx / sqrt(2); a missing ghost leaves a hole of dx.
        assert!(worst < 0.71 * DX, "{worst}");
        lattice_complete(&pts, &ghosts, &pts, 2.6 * DX);
    }

    /// A step on a tank's floor: its top corners are 270 degrees of fluid, its foot 90.
    #[test]
    fn a_step_is_lattice_complete_at_its_corners() {
        let pts = [
            v(0.0, 0.0),
            v(1.0, 0.0),
            v(1.0, 0.5),
            v(1.5, 0.5),
            v(1.5, 0.0),
            v(2.5, 0.0),
            v(2.5, 1.5),
            v(0.0, 1.5),
        ];
        let (ghosts, least, worst) = check(&pts, 3, &pts[1..5]);
        assert!(least > 0.999 * DX, "{least}");
        assert!(worst < 0.71 * DX, "{worst}");
        lattice_complete(&pts, &ghosts, &pts[1..5], 2.6 * DX);
    }

    /// Triangular bumps on a floor, slopes of 30 and 60 degrees: their feet turn by 30 and 60
    /// degrees (arcs; a skewed lattice), their apexes away from the fluid by 60 and 120 (the
    /// rows split along the bisector; at 120 the rows of one slope reach across the other's
    /// line and must be dropped).
    #[test]
    fn triangular_bumps_leave_no_gaps_and_no_repeats() {
        // Measured covering: 0.745 dx (30 deg), 0.950 dx (60 deg: the solid wedge under the
        // apex is 60 deg, and where the two slopes' rows meet along its bisector the repeats
        // leave holes wider than a lattice's 0.707 dx); least distances 0.611 and 0.634 dx.
        for (slope, expect_worst) in [(30f64, 0.8), (60f64, 1.0)] {
            let h = 0.5 * slope.to_radians().tan();
            let pts = [
                v(0.0, 0.0),
                v(1.0, 0.0),
                v(1.5, h),
                v(2.0, 0.0),
                v(3.0, 0.0),
                v(3.0, 1.5),
                v(0.0, 1.5),
            ];
            let (_, least, worst) = check(&pts, 3, &pts[1..4]);
            assert!(
                least >= 0.5 * DX && worst < expect_worst * DX,
                "{slope}: {least} {worst}"
            );
        }
        // A sharp triangle of a tank: its corners turn by about 153 degrees (arcs).
        let pts = [v(0.0, 0.0), v(2.0, 0.0), v(1.0, 0.5)];
        let (_, least, worst) = check(&pts, 3, &pts);
        // Measured: least 0.621 dx, covering 0.707 dx.
        assert!(least >= 0.5 * DX && worst < 0.8 * DX, "{least} {worst}");
    }

    #[test]
    fn a_wall_listed_twice_is_refused() {
        let wall = Segment::new(v(0.0, 0.0), v(1.0, 0.0));
        assert!(plugin(vec![wall], 2).ghosts().is_ok());
        match plugin(vec![wall, wall], 2).ghosts() {
            Err(SimError::Config { field, message }) => {
                assert_eq!(field, "walls");
                assert!(
                    message.contains("same spot DVec2(0.05, -0.05)"),
                    "{message}"
                );
            }
            other => panic!("expected a refusal, got {other:?}"),
        }
    }

    /// Across a periodic seam distances take the minimum image: a floor longer than the period
    /// loses its repeats there, and two floors that coincide across the seam are refused.
    #[test]
    fn repeats_and_coincidences_are_found_across_a_periodic_seam() {
        let periodic = Periodicity {
            x: Some(Periodic::along_x(0.0, 1.0)),
            y: None,
        };
        let long = plugin(vec![Segment::new(v(0.0, 0.0), v(1.1, 0.0))], 2);
        assert_eq!(long.layout(Periodicity::none()).unwrap().len(), 22);
        let wrapped = long.layout(periodic).unwrap();
        assert_eq!(wrapped.len(), 20);
        for (i, g) in wrapped.iter().enumerate() {
            for h in &wrapped[i + 1..] {
                let d = periodic.delta(g.position, h.position).length();
                assert!(d > 0.999 * DX, "{g:?} and {h:?}");
            }
        }
        let a = Segment::new(v(0.0, 0.0), v(0.5, 0.0));
        let b = Segment::new(v(1.0, 0.0), v(1.5, 0.0));
        let apart = plugin(vec![a, b], 2);
        assert!(apart.layout(Periodicity::none()).is_ok());
        assert!(matches!(
            apart.layout(periodic),
            Err(SimError::Config { field, .. }) if field == "walls"
        ));
    }
}

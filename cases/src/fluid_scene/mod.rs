//! A free-form fluid scene: fluid blocks and walls of any shape, written in the scene file
//! rather than in Rust. The built-in cases fix their geometry; this one takes it from the user:
//! rectangles filled with particles on a lattice, polylines as walls (the fluid on their left,
//! i.e. counter-clockwise around a tank), one wall treatment for all of them (`boundary`:
//! geometric reflection planes, optionally with mirror images completing the support; dynamic
//! boundary particles; virtual type I particles on the walls, optionally with Lennard-Jones
//! repulsion; repulsive walls that only push; type II ghost layers along the walls), the fluid
//! of the `fluid` settings.

mod conform;
mod report;

use crate::case::{Case, Scene};
use crate::failure::Failure;
use crate::report::{Outputs, RunLog};
use crate::settings::{FluidContext, FluidSettings, TimeStep};
use crate::treatment::RepulsiveLaw;
use crate::treatment::Treatment;
use serde::{Deserialize, Serialize};
use sph_engine::cell_grid::{Periodic, Periodicity};
use sph_engine::log::WallOutline;
use sph_engine::prelude::*;
use sph_systems::boundary::dynamic_boundary::DynamicBoundaryPlugin;
use sph_systems::boundary::geometric_reflection::GeometricReflectionPlugin;
use sph_systems::boundary::ghost_layers::GhostLayersPlugin;
use sph_systems::boundary::lennard_jones::{LennardJones, LennardJonesPlugin};
use sph_systems::boundary::motion::Motion;
use sph_systems::boundary::periodic::PeriodicPlugin;
use sph_systems::boundary::repulsive_walls::{RepulsiveWallPlugin, WallForce};
use sph_systems::boundary::virtual_type_i::{ContourSegment, VirtualTypeIPlugin};
use sph_systems::boundary::virtual_type_ii::GhostValues;
use sph_systems::boundary::walls::{Segment, Walls};
use sph_systems::fluid::{FluidParams, Integrator};
use sph_systems::open_boundary::{OpenBoundary, OpenBoundaryPlugin, OpenKind};
use sph_systems::outside_count::OutsideCount;
use sph_systems::probes::{FitOrder, Probes};
use sph_systems::wall_force::{ForceWall, WallForces};

/// A rectangle of fluid, filled at ((i + 1/2) dx, (j + 1/2) dx) from `min`, so that the
/// particles' volumes tile it exactly (its sides should be whole multiples of dx).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Block {
    pub min: (f64, f64),
    pub max: (f64, f64),
    /// Initial velocity, m/s.
    #[serde(default)]
    pub velocity: (f64, f64),
    /// Keep only the lattice points on the fluid side of the walls and at least dx/2 from them,
    /// instead of refusing the scene: water over a sloping beach, around an obstacle.
    #[serde(default)]
    pub clip: bool,
    /// A fluid block of any shape: the lattice points of min..max inside this polygon (its
    /// vertices in order, either way round; the even-odd rule), the others dropped. Empty:
    /// the whole rectangle.
    #[serde(default)]
    pub polygon: Vec<(f64, f64)>,
    /// With `clip`: `conform` rows of fluid laid along every oblique wall (one that no
    /// lattice axis follows: a beach, a slope, a curve), at (k + 1/2) dx from it and about dx
    /// apart along it (a curve's chords taken as one line), in place of the lattice points
    /// within `conform` dx of it (0: the lattice alone). The lattice clipped along such a wall leaves a gap of dx/2 on average
    /// between the wall and the fluid, so it holds less water than the block: over the beach
    /// of `beach-wave` 3 % less, its still water settled 3.9 mm low at dx = 1 cm.
    #[serde(default)]
    pub conform: usize,
}

impl Block {
    /// Whether lattice point x belongs to the block (inside its polygon, if it has one).
    pub fn holds(&self, x: DVec2) -> bool {
        let p = &self.polygon;
        if p.is_empty() {
            return true;
        }
        // Even-odd rule: count the edges a ray towards +x crosses.
        let mut inside = false;
        for k in 0..p.len() {
            let (a, b) = (v2(p[k]), v2(p[(k + 1) % p.len()]));
            if (a.y > x.y) != (b.y > x.y) {
                let at = a.x + (x.y - a.y) / (b.y - a.y) * (b.x - a.x);
                if x.x < at {
                    inside = !inside;
                }
            }
        }
        inside
    }
}

/// A wall: a polyline with the fluid on its left (going round a tank counter-clockwise).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Wall {
    pub points: Vec<(f64, f64)>,
    /// Join the last point to the first.
    #[serde(default)]
    pub closed: bool,
    /// How the wall moves (`fixed` when absent): `piston(...)`, `flap(...)`, `translation(...)`,
    /// `slide(...)`, under any treatment. The fluid's lattice is checked against the wall's rest
    /// position.
    #[serde(default)]
    pub motion: Motion,
    /// A name for the force of the fluid on this wall, logged every stats step as
    /// `force_<name>_x`, `force_<name>_y` (and their pressure and viscous parts; see
    /// [`sph_systems::wall_force`]); none: not measured.
    #[serde(default)]
    pub name: Option<String>,
}

/// A wave gauge: the depth of water at x, read as the fluid's volume per unit width under a
/// window of half width `half_width` (see [`crate::waves::elevation`]), logged as `gauge_<i>`
/// in the stats channel.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Gauge {
    pub x: f64,
    pub half_width: f64,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FluidScene {
    /// Particle spacing, m.
    pub dx: f64,
    pub blocks: Vec<Block>,
    pub walls: Vec<Wall>,
    /// `geometric(...)`: reflection planes (paper eq. 10), no wall particles; `dynamic(...)`:
    /// rows of dynamic boundary particles outside the wall lines; `virtual_type_i(...)`:
    /// particles on the wall lines in the SPH sums (with `lennard_jones: Some(r0_dx: ..)` they
    /// also repel); `repulsive(...)`: the lines only push the fluid (strength: g H by default);
    /// `virtual_type_ii(...)`: ghost layers along the walls, imposed or mirrored values.
    pub boundary: Treatment,
    /// The region particles must stay in, ((x_min, y_min), (x_max, y_max)); a particle leaving
    /// it is counted (`outside`) and one far outside stops the run. Default: the bounding box
    /// of the walls and blocks.
    #[serde(default)]
    pub domain: Option<((f64, f64), (f64, f64))>,
    /// The fluid (`ten_times_max_speed` takes the height of the fluid above its lowest point;
    /// a hydrostatic start puts p = rho0 |g| depth below the top of each block, along g).
    pub fluid: FluidSettings,
    /// Wave gauges (none when absent).
    #[serde(default)]
    pub gauges: Vec<Gauge>,
    /// Periodic directions (none when absent): `(x: Some(0.0, 1.0))` makes x periodic over
    /// [0, 1), the particles leaving one side coming back at the other and the sums seeing across
    /// the seam; the domain spans the period along a periodic axis.
    #[serde(default)]
    pub periodic: PeriodicAxes,
    /// Point probes (none when absent): the pressure and velocity at each point, logged every
    /// stats step as `probe_<i>_p`, `probe_<i>_u`, `probe_<i>_v` ([`sph_systems::probes`]).
    #[serde(default)]
    pub probes: Vec<(f64, f64)>,
    /// The order of the fit with which the probes and the named walls' forces read the fluid:
    /// `first` (the default) or `second` ([`sph_systems::probes::FitOrder`]).
    #[serde(default)]
    pub fit: FitOrder,
    /// Open boundaries (none when absent): inlets and outlets whose buffers of particles let
    /// the fluid in and out ([`sph_systems::open_boundary`]); their mass fluxes are logged as
    /// `open_<i>_mass_flux`.
    #[serde(default)]
    pub open: Vec<Open>,
}

/// An open boundary of a fluid scene: the line `from` -> `to` with the fluid on its left (as
/// walls), an inlet or an outlet, its buffer `layers` rows deep beyond the line (None: the
/// kernel's support and one row more). The walls beside it should run on past the line over the
/// buffer, so that the buffer's particles have walls too.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Open {
    pub from: (f64, f64),
    pub to: (f64, f64),
    /// `inflow(profile: uniform(U) | parabolic(U_max), ramp: s)` or `outflow(pressure: Some(p))`
    /// (`None`: the fluid's pressure).
    pub kind: OpenKind,
    #[serde(default)]
    pub layers: Option<usize>,
}

impl Open {
    /// The boundary for a kernel whose support is `support_dx` spacings.
    pub fn boundary(&self, support_dx: f64) -> OpenBoundary {
        OpenBoundary {
            line: Segment::new(v2(self.from), v2(self.to)),
            kind: self.kind,
            layers: self
                .layers
                .unwrap_or_else(|| (support_dx - 1e-9).ceil() as usize + 1),
        }
    }
}

/// The periodic directions of a scene, each as its range (start, end).
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PeriodicAxes {
    #[serde(default)]
    pub x: Option<(f64, f64)>,
    #[serde(default)]
    pub y: Option<(f64, f64)>,
}

impl PeriodicAxes {
    pub fn is_none(&self) -> bool {
        self.x.is_none() && self.y.is_none()
    }

    /// The engine's periodicity.
    pub fn periodicity(&self) -> Periodicity {
        Periodicity {
            x: self.x.map(|(a, b)| Periodic::along_x(a, b - a)),
            y: self.y.map(|(a, b)| Periodic::along_y(a, b - a)),
        }
    }

    /// Refuses a range that is empty, or shorter than three kernel supports (the neighbour
    /// search's cells would wrap onto themselves).
    fn check(&self, support: f64) -> Result<(), Invalid> {
        for (axis, r) in [("x", self.x), ("y", self.y)] {
            if let Some((a, b)) = r {
                if !(a.is_finite() && b.is_finite() && b > a) {
                    return Err((
                        format!("periodic.{axis}"),
                        format!("must be (start, end) with end > start, got ({a}, {b})"),
                    ));
                }
                if b - a < 3.0 * support {
                    return Err((
                        format!("periodic.{axis}"),
                        format!(
                            "the period {} m is shorter than three kernel supports ({} m)",
                            b - a,
                            3.0 * support
                        ),
                    ));
                }
            }
        }
        Ok(())
    }
}

fn v2(p: (f64, f64)) -> DVec2 {
    DVec2::new(p.0, p.1)
}

/// A rule broken by the scene: the field (as a dotted path, with list indices) and why.
type Invalid = (String, String);

fn positive(field: &str, v: f64) -> Result<(), Invalid> {
    if v > 0.0 && v.is_finite() {
        Ok(())
    } else {
        Err((field.into(), format!("must be positive, got {v}")))
    }
}

impl Case for FluidScene {
    const NAME: &'static str = "fluid";
    const TAG: &'static str = "fluid";
    const ABOUT: &'static str =
        "your own scene: fluid blocks and walls of any shape, fixed or moving (a file with `case: fluid(...)`; examples in cases/examples/)";

    fn validate(&self) -> Result<(), (String, String)> {
        self.check()
    }
    fn build(scene: &Scene<Self>) -> SimResult<Simulation> {
        build(&scene.case, scene.dt, scene.stats_every)
    }
    fn report(run: &RunLog<Self>, out: &mut Outputs) -> Result<(), Failure> {
        report::report_run(run, out)
    }
    fn bench(scene: &Scene<Self>, steps: u64) -> Vec<Scene<Self>> {
        report::bench(scene, steps)
    }
}

impl FluidScene {
    /// Check the scene; errors name the field (`blocks[1].max`, `walls[0].points[2]`).
    pub fn check(&self) -> Result<(), Invalid> {
        positive("dx", self.dx)?;
        if self.blocks.is_empty() {
            return Err((
                "blocks".into(),
                "a scene needs at least one fluid block".into(),
            ));
        }
        let mut count = 0.0;
        for (i, b) in self.blocks.iter().enumerate() {
            let (lo, hi) = (v2(b.min), v2(b.max));
            if !(lo.is_finite() && hi.is_finite() && v2(b.velocity).is_finite()) {
                return Err((format!("blocks[{i}]"), "coordinates must be finite".into()));
            }
            if !(hi.x > lo.x && hi.y > lo.y) {
                return Err((
                    format!("blocks[{i}].max"),
                    format!(
                        "must lie above and right of min {:?}, got {:?}",
                        b.min, b.max
                    ),
                ));
            }
            if !b.polygon.is_empty() {
                if b.polygon.len() < 3 {
                    return Err((
                        format!("blocks[{i}].polygon"),
                        format!(
                            "a polygon needs at least three vertices, got {}",
                            b.polygon.len()
                        ),
                    ));
                }
                if let Some(k) = b.polygon.iter().position(|&p| !v2(p).is_finite()) {
                    return Err((format!("blocks[{i}].polygon[{k}]"), "must be finite".into()));
                }
            }
            if b.conform > 0 && !b.clip || b.conform > 8 {
                return Err((
                    format!("blocks[{i}].conform"),
                    format!(
                        "must be 0 to 8 rows, on a block with `clip: true`, got {}{}",
                        b.conform,
                        if b.clip { "" } else { " without clip" }
                    ),
                ));
            }
            count += ((hi - lo) / self.dx)
                .round()
                .max(DVec2::ZERO)
                .element_product();
        }
        if !(1.0..=4e6).contains(&count) {
            return Err((
                "dx".into(),
                format!(
                    "gives {count} fluid particles; a scene needs at least one and at most 4e6"
                ),
            ));
        }
        self.periodic.check(self.fluid.support_dx * self.dx)?;
        if let Treatment::VirtualTypeII(t) = &self.boundary {
            if t.values == crate::treatment::GhostValues::Adami {
                return Err((
                    "boundary.virtual_type_ii.values".into(),
                    "free-form walls take `imposed` or `mirrored` ghosts (`adami` serves the cavity's box)".into(),
                ));
            }
        }
        self.boundary.check()?;
        self.fluid.check()?;
        for (i, w) in self.walls.iter().enumerate() {
            if w.points.len() < 2 {
                return Err((
                    format!("walls[{i}].points"),
                    format!("a wall needs at least two points, got {}", w.points.len()),
                ));
            }
            for (k, p) in w.points.iter().enumerate() {
                if !v2(*p).is_finite() {
                    return Err((format!("walls[{i}].points[{k}]"), "must be finite".into()));
                }
            }
            w.motion
                .validate()
                .map_err(|(f, m)| (format!("walls[{i}].motion.{f}"), m))?;
            if let Some(name) = &w.name {
                let word = |c: char| c.is_ascii_alphanumeric() || c == '_' || c == '-';
                if name.is_empty() || !name.chars().all(word) {
                    return Err((
                        format!("walls[{i}].name"),
                        format!("must be letters, digits, `_` or `-` (a stats key), got {name:?}"),
                    ));
                }
                if self.walls[..i]
                    .iter()
                    .any(|o| o.name.as_ref() == Some(name))
                {
                    return Err((
                        format!("walls[{i}].name"),
                        format!("`{name}` names an earlier wall too"),
                    ));
                }
            }
            for (k, pair) in w.points.windows(2).enumerate() {
                if pair[0] == pair[1] {
                    return Err((
                        format!("walls[{i}].points[{}]", k + 1),
                        format!(
                            "repeats the point before it, {:?}: a wall piece needs a length",
                            pair[0]
                        ),
                    ));
                }
            }
        }
        if let Some((lo, hi)) = self.domain {
            let (lo, hi) = (v2(lo), v2(hi));
            if !(lo.is_finite() && hi.is_finite() && hi.x > lo.x && hi.y > lo.y) {
                return Err((
                    "domain".into(),
                    format!(
                        "must be ((x_min, y_min), (x_max, y_max)) with max > min, got {:?}",
                        self.domain
                    ),
                ));
            }
            for (i, b) in self.blocks.iter().enumerate() {
                let inside = |p: DVec2| p.x >= lo.x && p.y >= lo.y && p.x <= hi.x && p.y <= hi.y;
                if !(inside(v2(b.min)) && inside(v2(b.max))) {
                    return Err((
                        format!("blocks[{i}].min"),
                        format!(
                            "the block {:?}..{:?} is not inside the domain {:?}..{:?}",
                            b.min,
                            b.max,
                            (lo.x, lo.y),
                            (hi.x, hi.y)
                        ),
                    ));
                }
            }
        }
        let (lo, hi) = self.domain();
        for (i, g) in self.gauges.iter().enumerate() {
            if !(g.x >= lo.x && g.x <= hi.x) {
                return Err((
                    format!("gauges[{i}].x"),
                    format!(
                        "must lie in the domain, {} to {} m, got {}",
                        lo.x, hi.x, g.x
                    ),
                ));
            }
            if !(g.half_width > 0.0 && g.half_width.is_finite()) {
                return Err((
                    format!("gauges[{i}].half_width"),
                    format!("must be positive, got {}", g.half_width),
                ));
            }
        }
        for (i, x) in self.probes.iter().enumerate() {
            if !v2(*x).is_finite() {
                return Err((format!("probes[{i}]"), "must be finite".into()));
            }
        }
        for (i, o) in self.open.iter().enumerate() {
            let b = o.boundary(self.fluid.support_dx);
            if !(v2(o.from).is_finite() && v2(o.to).is_finite()) {
                return Err((format!("open[{i}].to"), "must be finite".into()));
            }
            b.check(self.dx)
                .map_err(|(f, m)| (format!("open[{i}].{f}"), m))?;
            if let Some((_, x)) = self
                .particles()
                .into_iter()
                .find(|&(_, x)| b.line.side(x) < 0.0 && (0.0..=1.0).contains(&b.line.along(x)))
            {
                return Err((
                    format!("open[{i}]"),
                    format!(
                        "a fluid particle at ({:.6}, {:.6}) lies beyond the open boundary's line (the fluid keeps to its left, as with walls)",
                        x.x, x.y
                    ),
                ));
            }
        }
        self.check_overlaps()?;
        if self.particles().is_empty() {
            return Err((
                "blocks".into(),
                "no fluid particle is left once the clipped blocks drop those outside the walls"
                    .into(),
            ));
        }
        Ok(())
    }

    /// No fluid particle may sit on the far side of a wall or closer than dx/2 to it: there
    /// it would overlap the wall's particles (dynamic walls, spawned from dx/2 outside) or
    /// start beyond the reflection plane (geometric walls).
    fn check_overlaps(&self) -> Result<(), Invalid> {
        let segments = self.segments();
        for (i, x) in self.lattice() {
            if self.blocks[i].clip {
                continue;
            }
            if let Some((reason, wall)) = self.misplaced(x, &segments) {
                return Err((
                    format!("blocks[{i}].min"),
                    format!(
                        "a fluid particle at ({:.6}, {:.6}) {reason} walls[{wall}] (walls keep the fluid on their left: go round a tank counter-clockwise; or set `clip: true` on the block to drop such particles)",
                        x.x, x.y
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Why a fluid particle at x may not start there (on the far side of the nearest wall, or
    /// closer than dx/2 to it), and which wall; None where it may.
    fn misplaced(&self, x: DVec2, segments: &[(usize, Segment)]) -> Option<(&'static str, usize)> {
        let tol = 1e-9 * self.dx;
        let (mut best, mut d_best) = (Vec::new(), f64::INFINITY);
        for (k, (w, s)) in segments.iter().enumerate() {
            let d = s.distance(x);
            if d < d_best - tol {
                (best, d_best) = (vec![(k, *w)], d);
            } else if d <= d_best + tol {
                best.push((k, *w));
            }
        }
        let wrong_side = best.iter().find(|(k, _)| segments[*k].1.side(x) < 0.0);
        if let Some((_, w)) = wrong_side {
            Some(("lies on the far side of", *w))
        } else if d_best < 0.5 * self.dx - tol {
            Some((
                "is closer than dx/2 to (it would overlap the wall)",
                best[0].1,
            ))
        } else {
            None
        }
    }

    /// The wall segments, each with the index of its wall.
    pub fn segments(&self) -> Vec<(usize, Segment)> {
        let mut out = Vec::new();
        for (i, w) in self.walls.iter().enumerate() {
            let mut pts: Vec<DVec2> = w.points.iter().map(|&p| v2(p)).collect();
            if w.closed && pts.first() != pts.last() {
                pts.push(pts[0]);
            }
            out.extend(pts.windows(2).map(|p| (i, Segment::new(p[0], p[1]))));
        }
        out
    }

    /// The rectangle block i's particle volumes fill: from min, a whole number of spacings
    /// (the nearest to the block's size) each way.
    pub fn filled(&self, i: usize) -> (DVec2, DVec2) {
        let (lo, hi) = (v2(self.blocks[i].min), v2(self.blocks[i].max));
        (lo, lo + ((hi - lo) / self.dx).round() * self.dx)
    }

    /// The fluid particles' positions, each with the index of its block: every block's lattice,
    /// less the points a clipped block drops.
    pub fn particles(&self) -> Vec<(usize, DVec2)> {
        let segments = self.segments();
        let tol = 1e-9 * self.dx;
        let mut out: Vec<(usize, DVec2)> = self
            .lattice()
            .into_iter()
            .filter(|&(i, x)| {
                let b = &self.blocks[i];
                !b.clip
                    || (self.misplaced(x, &segments).is_none()
                        && !self.in_conforming_band(x, b.conform, &segments, tol))
            })
            .collect();
        for (i, b) in self.blocks.iter().enumerate() {
            if b.clip && b.conform > 0 {
                let rows = self.conforming_rows(i, &segments, &out);
                out.extend(rows.into_iter().map(|x| (i, x)));
            }
        }
        out
    }

    /// Whether a lattice point lies within `rows` dx of an oblique wall that is its nearest:
    /// there the conforming rows take its place.
    fn in_conforming_band(
        &self,
        x: DVec2,
        rows: usize,
        segments: &[(usize, Segment)],
        tol: f64,
    ) -> bool {
        if rows == 0 {
            return false;
        }
        let nearest = nearest_wall(x, segments);
        segments
            .iter()
            .filter(|(_, s)| oblique(s))
            .map(|(_, s)| s.distance(x))
            .any(|d| d < rows as f64 * self.dx - tol && d <= nearest + tol)
    }

    /// Block i's rows along its oblique walls (see [`Block::conform`]): row k at (k + 1/2) dx
    /// on the fluid side of each run of walls that continue each other at small turns (a
    /// curve's chords as one line), about dx apart along it ([`conform::offset_rows`]). A
    /// point is kept where it lies in the block, is placed rightly (as a lattice point), is
    /// no nearer any wall than its row's offset, and lies at least dx/2 from every particle
    /// placed before it (`placed`, then the rows).
    fn conforming_rows(
        &self,
        i: usize,
        segments: &[(usize, Segment)],
        placed: &[(usize, DVec2)],
    ) -> Vec<DVec2> {
        let b = &self.blocks[i];
        let (dx, tol) = (self.dx, 1e-9 * self.dx);
        let (lo, hi) = self.filled(i);
        // Placed points by cell of side dx: a point's neighbours within dx/2 lie in the 3 x 3
        // cells around its own.
        let cell = |x: DVec2| ((x.x / dx).floor() as i64, (x.y / dx).floor() as i64);
        let mut grid: std::collections::HashMap<(i64, i64), Vec<DVec2>> = Default::default();
        for &(_, x) in placed {
            grid.entry(cell(x)).or_default().push(x);
        }
        let mut kept = Vec::new();
        let walls: Vec<Segment> = segments.iter().map(|(_, s)| *s).collect();
        for k in 0..b.conform {
            let d = (k as f64 + 0.5) * dx;
            for x in conform::offset_rows(&walls, d, dx, tol, oblique) {
                let inside = x.cmpgt(lo).all() && x.cmplt(hi).all() && b.holds(x);
                if !(inside
                    && self.misplaced(x, segments).is_none()
                    && nearest_wall(x, segments) >= d - tol)
                {
                    continue;
                }
                let (cx, cy) = cell(x);
                let crowded = (cx - 1..=cx + 1)
                    .flat_map(|a| (cy - 1..=cy + 1).map(move |b| (a, b)))
                    .filter_map(|c| grid.get(&c))
                    .flatten()
                    .any(|y| y.distance(x) < 0.5 * dx - tol);
                if !crowded {
                    grid.entry((cx, cy)).or_default().push(x);
                    kept.push(x);
                }
            }
        }
        kept
    }

    /// Every block's lattice points, each with the index of its block.
    fn lattice(&self) -> Vec<(usize, DVec2)> {
        let mut out = Vec::new();
        for (i, b) in self.blocks.iter().enumerate() {
            let (lo, hi) = (v2(b.min), v2(b.max));
            let n = ((hi - lo) / self.dx).round();
            for j in 0..n.y as usize {
                for k in 0..n.x as usize {
                    let x = lo + DVec2::new(k as f64 + 0.5, j as f64 + 0.5) * self.dx;
                    if b.holds(x) {
                        out.push((i, x));
                    }
                }
            }
        }
        out
    }

    /// The domain: as given, or the bounding box of the walls and blocks.
    pub fn domain(&self) -> (DVec2, DVec2) {
        let (mut lo, mut hi) = self.given_domain();
        // Along a periodic axis the particles stay in the period.
        if let Some((a, b)) = self.periodic.x {
            (lo.x, hi.x) = (a, b);
        }
        if let Some((a, b)) = self.periodic.y {
            (lo.y, hi.y) = (a, b);
        }
        (lo, hi)
    }

    /// The domain as given, or the bounding box of the walls and blocks.
    fn given_domain(&self) -> (DVec2, DVec2) {
        if let Some((lo, hi)) = self.domain {
            return (v2(lo), v2(hi));
        }
        let mut lo = DVec2::splat(f64::INFINITY);
        let mut hi = DVec2::splat(f64::NEG_INFINITY);
        let points = self.walls.iter().flat_map(|w| w.points.iter().copied());
        let corners = self.blocks.iter().flat_map(|b| [b.min, b.max]);
        for p in points.chain(corners) {
            lo = lo.min(v2(p));
            hi = hi.max(v2(p));
        }
        (lo, hi)
    }

    /// Height of the fluid along -g from its lowest to its highest particle (for the sound
    /// speed rule), m.
    fn fluid_height(&self) -> f64 {
        let up = -self.fluid.gravity().normalize_or_zero();
        let heights = self.particles().into_iter().map(|(_, x)| x.dot(up));
        let (lo, hi) = heights.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), y| {
            (l.min(y), h.max(y))
        });
        (hi - lo + self.dx).max(self.dx)
    }

    /// What the fluid settings need to know of the scene; `auto` steps as the dam break
    /// does: Euler at the fixed dt with geometric walls, symplectic at 0.2 of the bound (at most
    /// the scene's dt) with dynamic ones.
    pub fn context(&self, dt: f64, stats_every: u64) -> FluidContext {
        // Walls made of particles or forces step by the bound, which sees their push.
        let (auto_integrator, auto_time_step) = match self.boundary {
            Treatment::Geometric(_) => (Integrator::Euler, TimeStep::Fixed { cfl: 0.4 }),
            _ => (
                Integrator::Symplectic,
                TimeStep::Adaptive {
                    cfl: 0.2,
                    dt_max: None,
                },
            ),
        };
        let height = self.fluid_height();
        FluidContext {
            dx: self.dx,
            domain: self.domain(),
            height,
            surface: self.top(),
            flow_speed: (2.0 * self.fluid.gravity().length() * height).sqrt(),
            dt,
            auto_integrator,
            auto_time_step,
            stats_every,
            fused_continuity: !self.boundary.wall_continuity(),
        }
    }

    /// The highest point of the fluid's volumes along -g (the modified pressure's surface), m.
    fn top(&self) -> f64 {
        let up = -self.fluid.gravity().normalize_or_zero();
        (0..self.blocks.len())
            .map(|i| self.block_top(i, up))
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// The highest corner of block i's particle volumes along `up`.
    fn block_top(&self, i: usize, up: DVec2) -> f64 {
        let (lo, hi) = self.filled(i);
        let corners = [lo, hi, DVec2::new(lo.x, hi.y), DVec2::new(hi.x, lo.y)];
        let top = |pts: &mut dyn Iterator<Item = DVec2>| {
            pts.map(|c| c.dot(up)).fold(f64::NEG_INFINITY, f64::max)
        };
        let rect = top(&mut corners.into_iter());
        let polygon = &self.blocks[i].polygon;
        if polygon.is_empty() {
            rect
        } else {
            // The polygon's highest vertex, where it lies below the rectangle's top.
            rect.min(top(&mut polygon.iter().map(|&p| v2(p))))
        }
    }

    /// The strength of a wall's push when the scene does not give one: g H, of the order of
    /// the pressure force per unit mass on the fluid next to a wall at rest (g H / h) times the
    /// push's range (about h), m^2/s^2.
    pub fn wall_push_scale(&self) -> f64 {
        self.fluid.gravity().length() * self.fluid_height()
    }

    pub fn sound_speed(&self) -> f64 {
        self.fluid.sound_speed(&self.context(1.0, 1))
    }

    /// The fluid's physical parameters.
    pub fn fluid_params(&self) -> FluidParams {
        self.fluid
            .params(&self.context(1.0, 1), self.boundary.wall_viscosity())
    }
}

/// A segment that no lattice axis follows: along one that does, the lattice lies parallel
/// to the wall already.
fn oblique(s: &Segment) -> bool {
    let n = s.normal();
    n.x.abs() > 1e-9 && n.y.abs() > 1e-9
}

/// The distance from x to the nearest wall segment (infinite without walls).
fn nearest_wall(x: DVec2, segments: &[(usize, Segment)]) -> f64 {
    segments
        .iter()
        .map(|(_, s)| s.distance(x))
        .fold(f64::INFINITY, f64::min)
}

/// Build the scene. `dt` is the fixed step, or the largest one when adaptive.
pub fn build(p: &FluidScene, dt: f64, stats_every: u64) -> SimResult<Simulation> {
    p.check().map_err(|(f, m)| SimError::config(&f, m))?;
    let mut sim = Simulation::new();
    let ctx = p.context(dt, stats_every);
    let plugin = p.fluid.plugin(&ctx, p.boundary.wall_viscosity());
    let fluid = plugin.params;
    let dx = p.dx;
    let up = -fluid.gravity.normalize_or_zero();
    for (i, x) in p.particles() {
        let b = &p.blocks[i];
        // Depth along g below the highest corner of the block's particle volumes.
        let depth = (p.block_top(i, up) - x.dot(up)).max(0.0);
        let rho = p.fluid.initial_density(&fluid, depth);
        let e = plugin.spawn(&mut sim.world, x, v2(b.velocity), rho, rho * dx * dx);
        sim.world.insert_one(e, Origin(x)).expect("just spawned");
        if let Some(c) = p.fluid.surface_component() {
            sim.world.insert_one(e, c).expect("just spawned");
        }
    }
    let motions: Vec<Motion> = p.walls.iter().map(|w| w.motion).collect();
    let walls = WallScene {
        dx,
        fluid,
        support_dx: p.fluid.support_dx,
        push_scale: p.wall_push_scale(),
    };
    // Periodicity first: the walls' layouts take the minimum image across the seams.
    if !p.periodic.is_none() {
        sim.add_plugin(&PeriodicPlugin {
            periodicity: p.periodic.periodicity(),
        })?;
    }
    let segments = p.segments();
    if !segments.is_empty() {
        add_walls(&mut sim, &p.boundary, &segments, &motions, &walls)?;
    }
    refuse_coincident(&sim.world, p.periodic.periodicity(), 1e-6 * dx)?;
    p.fluid.add_to(&mut sim, &plugin, &ctx)?;
    let every = stats_every.max(1);
    if !p.open.is_empty() {
        // After the fluid: its integrator decides what the buffers' particles carry.
        sim.add_plugin(&OpenBoundaryPlugin {
            boundaries: p
                .open
                .iter()
                .map(|o| o.boundary(p.fluid.support_dx))
                .collect(),
            dx,
            every,
        })?;
    }
    if !p.probes.is_empty() {
        sim.add_system(
            Stage::Diagnostics,
            Probes {
                points: p.probes.iter().map(|&x| v2(x)).collect(),
                every,
                fit: p.fit,
            },
        );
    }
    let named: Vec<ForceWall> = p
        .walls
        .iter()
        .enumerate()
        .filter_map(|(i, w)| {
            Some(ForceWall {
                name: w.name.clone()?,
                segments: segments
                    .iter()
                    .filter(|(k, _)| *k == i)
                    .map(|(_, s)| *s)
                    .collect(),
                motion: w.motion,
                no_slip: p.boundary.no_slip(),
            })
        })
        .collect();
    if !named.is_empty() {
        sim.add_system(
            Stage::Diagnostics,
            WallForces {
                walls: named,
                piece: 0.5 * dx,
                every,
                fit: p.fit,
            },
        );
    }
    let (lo, hi) = ctx.domain;
    sim.add_system(
        Stage::Diagnostics,
        OutsideCount::new(
            ("outside", "outside_max"),
            Box::new(move |x| x.x >= lo.x && x.y >= lo.y && x.x <= hi.x && x.y <= hi.y),
        ),
    );
    sim.add_system(
        Stage::Diagnostics,
        SceneStats {
            domain: ctx.domain,
            gravity: fluid.gravity,
            every: stats_every.max(1),
            crossed_max: 0,
            gauges: p.gauges.iter().map(|g| (g.x, g.half_width)).collect(),
        },
    );
    Ok(sim)
}

/// Build the scene with its fluid started from a field: `field(x)` gives the velocity and the
/// pressure at each fluid particle's position (its density follows from the pressure by the
/// equation of state, its mass from the density and dx^2): a vortex, a stretching drop, a flow
/// with its pressure field.
pub fn build_with_field(
    p: &FluidScene,
    dt: f64,
    stats_every: u64,
    field: impl Fn(DVec2) -> (DVec2, f64),
) -> SimResult<Simulation> {
    let mut sim = build(p, dt, stats_every)?;
    let params = p.fluid_params();
    let area = p.dx * p.dx;
    for (x, v, rho, m, _) in sim
        .world
        .query_mut::<(&Position, &mut Velocity, &mut Density, &mut Mass, &Fluid)>()
    {
        let (u, pressure) = field(x.0);
        v.0 = u;
        rho.0 = params.density_for(pressure);
        m.0 = rho.0 * area;
    }
    Ok(sim)
}

/// Refuses a scene with two particles on one spot (within `tol`, by the minimum image across
/// periodic seams), fluid or wall, naming the position: the layouts never make one, but walls
/// listed twice or overlapping walls of different motions would.
pub fn refuse_coincident(world: &World, periodicity: Periodicity, tol: f64) -> SimResult<()> {
    let x: Vec<DVec2> = world
        .query::<&Position>()
        .iter()
        .map(|p| periodicity.wrap(p.0))
        .collect();
    if x.is_empty() {
        return Ok(());
    }
    let grid = sph_engine::cell_grid::CellGrid::build_periodic(&x, 1e3 * tol, periodicity)
        .map_err(|e| SimError::config("dx", e))?;
    for (i, &xi) in x.iter().enumerate() {
        let mut hit = None;
        grid.for_each_candidate(xi, |j| {
            if j as usize > i && periodicity.delta(xi, x[j as usize]).length() < tol {
                hit = Some(j as usize);
            }
        });
        if let Some(j) = hit {
            return Err(SimError::config(
                "walls",
                format!(
                    "two particles on one spot, ({:.6}, {:.6}) and ({:.6}, {:.6}): a wall listed twice, walls that overlap, or a wall's end on another wall of a different motion (lift a moving wall's foot half a spacing off the floor)",
                    xi.x, xi.y, x[j].x, x[j].y
                ),
            ));
        }
    }
    Ok(())
}

/// Add walls under `boundary`, for any fluid case: `segments` each with the index of its wall,
/// `motions` by wall index, `push_scale` the strength of a wall's push
/// where the treatment does not give one (g H: see [`FluidScene::wall_push_scale`]). Type II
/// ghost layers follow the walls ([`GhostLayersPlugin`]).
pub fn add_walls(
    sim: &mut Simulation,
    boundary: &Treatment,
    segments: &[(usize, Segment)],
    motions: &[Motion],
    scene: &WallScene,
) -> SimResult<()> {
    let WallScene {
        dx,
        fluid,
        support_dx,
        push_scale,
    } = *scene;
    let rho0 = fluid.rho0;
    let lines = || segments.iter().map(|(_, s)| *s).collect::<Vec<Segment>>();
    // The optional Lennard-Jones push of the wall particles (type I, the first ghost layer).
    let repel = |sim: &mut Simulation, lj: Option<crate::treatment::LennardJonesWall>| match lj {
        Some(l) => sim.add_plugin(&LennardJonesPlugin {
            law: LennardJones::paper(l.r0_dx * dx, l.strength.unwrap_or(push_scale)),
        }),
        None => Ok(()),
    };
    match boundary {
        Treatment::Geometric(g) => sim.add_plugin(&GeometricReflectionPlugin {
            walls: lines(),
            restitution: g.restitution,
            images: g.images,
            motions: segments
                .iter()
                .map(|(i, _)| motions.get(*i).copied().unwrap_or_default())
                .collect(),
        }),
        Treatment::Dynamic(d) => {
            for (motion, walls) in by_motion(segments, motions) {
                sim.add_plugin(&DynamicBoundaryPlugin {
                    walls,
                    dx,
                    layers: d.layers,
                    rho0,
                    motion,
                    density: d.density,
                })?;
            }
            Ok(())
        }
        Treatment::VirtualTypeI(t) => {
            let spacing = t.spacing_dx * dx;
            for (motion, walls) in by_motion(segments, motions) {
                sim.add_plugin(&VirtualTypeIPlugin {
                    segments: walls
                        .into_iter()
                        .map(|s| ContourSegment {
                            a: s.a,
                            b: s.b,
                            temperature: None,
                            velocity: None,
                        })
                        .collect(),
                    spacing,
                    // Each contour particle stands for a strip `spacing` long and dx deep.
                    volume: spacing * dx,
                    density: rho0,
                    motion,
                })?;
            }
            repel(sim, t.lennard_jones)
        }
        Treatment::Repulsive(t) => {
            for (motion, walls) in by_motion(segments, motions) {
                sim.add_plugin(&RepulsiveWallPlugin {
                    walls,
                    force: match t.law {
                        RepulsiveLaw::LennardJones => WallForce::PAPER,
                        RepulsiveLaw::MonaghanKos => WallForce::MonaghanKos,
                    },
                    r0: t.r0_dx * dx,
                    strength: t.strength.unwrap_or(push_scale),
                    motion,
                    wall_pressure: t.wall_pressure,
                })?;
            }
            Ok(())
        }
        Treatment::VirtualTypeII(t) => {
            let values = match t.values {
                crate::treatment::GhostValues::Imposed => GhostValues::Imposed,
                crate::treatment::GhostValues::Mirrored => GhostValues::Mirrored,
                crate::treatment::GhostValues::Adami => {
                    return Err(SimError::config(
                        "boundary.virtual_type_ii.values",
                        "walls of any angle take `imposed` or `mirrored` ghosts (`adami` serves the cavity's box)",
                    ))
                }
            };
            for (motion, walls) in by_motion(segments, motions) {
                sim.add_plugin(&GhostLayersPlugin {
                    walls,
                    dx,
                    layers: t
                        .layers
                        .unwrap_or_else(|| (support_dx - 1e-9).ceil() as usize),
                    values,
                    slip: t.slip,
                    continuity: t.continuity,
                    fluid,
                    motion,
                })?;
            }
            repel(sim, t.lennard_jones)
        }
    }
}

/// The segments grouped by the motion of their wall (`motions` by wall index, fixed where
/// missing): the fixed ones first, as one group (consecutive pieces then join at their corners),
/// then one group per moving wall, in the walls' order.
fn by_motion(segments: &[(usize, Segment)], motions: &[Motion]) -> Vec<(Motion, Vec<Segment>)> {
    let motion = |i: usize| motions.get(i).copied().unwrap_or_default();
    let of = |keep: &dyn Fn(usize) -> bool| -> Vec<Segment> {
        segments
            .iter()
            .filter(|(i, _)| keep(*i))
            .map(|(_, s)| *s)
            .collect()
    };
    let mut out = Vec::new();
    let fixed = of(&|i| motion(i).is_fixed());
    if !fixed.is_empty() {
        out.push((Motion::Fixed, fixed));
    }
    for (i, m) in motions.iter().enumerate() {
        let own = of(&|j| j == i);
        if !m.is_fixed() && !own.is_empty() {
            out.push((*m, own));
        }
    }
    out
}

/// What walls need to know of their scene.
#[derive(Clone, Copy, Debug)]
pub struct WallScene {
    /// The fluid's spacing, m.
    pub dx: f64,
    pub fluid: FluidParams,
    /// The kernel support in spacings (ghost layers cover it).
    pub support_dx: f64,
    /// The strength of a wall's push where the treatment gives none, m^2/s^2.
    pub push_scale: f64,
}

/// What the stats channel carries: energies, the fastest particle, the fluid beyond a wall
/// (`crossed`, and `crossed_max` the most at any stats step). The fluid outside the domain (now
/// and the most at once, counted every step) is the scene's [`OutsideCount`].
pub struct SceneStats {
    domain: (DVec2, DVec2),
    gravity: DVec2,
    every: u64,
    /// The most fluid particles found beyond a wall at a stats step.
    crossed_max: usize,
    /// (x, half width) of each wave gauge.
    gauges: Vec<(f64, f64)>,
}

/// The stats key of gauge i.
pub fn gauge_key(i: usize) -> String {
    format!("gauge_{i}")
}

/// The figures of one step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SceneFigures {
    pub mass: f64,
    /// Kinetic and potential energy per unit depth (potential -m g . x), J/m.
    pub kinetic: f64,
    pub potential: f64,
    pub max_speed: f64,
    pub outside: usize,
}

pub fn figures(world: &World, domain: (DVec2, DVec2), gravity: DVec2) -> SceneFigures {
    let (lo, hi) = domain;
    let mut f = SceneFigures::default();
    for (x, v, m, _) in world
        .query::<(&Position, &Velocity, &Mass, &Fluid)>()
        .iter()
    {
        let s = v.0.length();
        f.mass += m.0;
        f.kinetic += 0.5 * m.0 * s * s;
        f.potential -= m.0 * gravity.dot(x.0);
        f.max_speed = f.max_speed.max(s);
        let x = x.0;
        if !(x.x >= lo.x && x.y >= lo.y && x.x <= hi.x && x.y <= hi.y) {
            f.outside += 1;
        }
    }
    f
}

/// Fluid particles on the far side of the walls where they are now (the scene's outline, moved
/// with moving walls): those whose nearest wall segment (any of them, at a tie: a particle beyond
/// a tank's corner is behind both) has them behind it.
pub fn crossed(world: &World, outline: Option<&WallOutline>) -> usize {
    let Some(outline) = outline else {
        return 0;
    };
    let mut segments = Vec::new();
    for line in outline.lines() {
        let mut p = line.points_2d();
        if line.closed && p.len() > 2 {
            p.push(p[0]);
        }
        segments.extend(p.windows(2).map(|w| Segment::new(w[0], w[1])));
    }
    let Ok(walls) = Walls::new(segments) else {
        return 0;
    };
    let mut near = Vec::new();
    let mut n = 0;
    for (x, _) in world.query::<(&Position, &Fluid)>().iter() {
        let d = walls.clearance(x.0);
        walls.within(x.0, d * (1.0 + 1e-9) + 1e-12, &mut near);
        if near.iter().any(|&k| walls.segments[k].side(x.0) < 0.0) {
            n += 1;
        }
    }
    n
}

impl SceneStats {
    fn update(&mut self, world: &World, res: &mut Resources, all: bool) {
        let step = res.expect::<Clock>().step;
        if all || step.is_multiple_of(self.every) {
            let f = figures(world, self.domain, self.gravity);
            let crossed = crossed(world, res.get::<WallOutline>());
            self.crossed_max = self.crossed_max.max(crossed);
            let s = res.expect_mut::<Stats>();
            s.set("crossed", crossed as f64);
            s.set("crossed_max", self.crossed_max as f64);
            s.set("mass", f.mass);
            s.set("kinetic_energy", f.kinetic);
            s.set("potential_energy", f.potential);
            s.set("max_speed", f.max_speed);
            for (i, &(x, b)) in self.gauges.iter().enumerate() {
                s.set(&gauge_key(i), crate::waves::elevation(world, x, b, 0.0));
            }
        }
    }
}

impl System for SceneStats {
    fn name(&self) -> &str {
        "scene_figures"
    }
    fn start(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        self.update(world, res, true);
        Ok(())
    }
    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        self.update(world, res, false);
        Ok(())
    }
    fn needs_scene_at(&self, clock: &Clock) -> bool {
        clock.step.is_multiple_of(self.every)
    }
    fn finish(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        self.update(world, res, true);
        Ok(())
    }
}

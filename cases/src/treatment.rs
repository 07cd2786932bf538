//! Boundary treatments by name: one vocabulary for every scene's `boundary` field.
//!
//! ```text
//! virtual_type_i(spacing_dx: 0.5, lennard_jones: Some(r0_dx: 0.5, strength: Some(1e-2)), wall_viscosity: 1.0)
//! virtual_type_ii(values: imposed | mirrored | adami, layers: None, lennard_jones: None, slip: no_slip | free_slip, continuity: ghost | wall)
//! repulsive(law: lennard_jones | monaghan_kos, r0_dx: 0.5, strength: None)
//! dynamic(layers: 2, density: continuity | ghost_node, wall_viscosity: 1.0)
//! geometric(restitution: 1.0, images: true)
//! ```
//!
//! Every field has a default, so a bare name selects a treatment (`--set boundary=dynamic`).
//! Each case resolves the treatment to the plugins that build it for its geometry (see
//! [`Treatment::refused`] for one that cannot serve a scene yet).

use serde::{Deserialize, Serialize};
use sph_systems::boundary::dynamic_boundary::BoundaryDensityModel;
pub use sph_systems::boundary::ghost_layers::Slip;
pub use sph_systems::boundary::virtual_type_ii::GhostContinuity;

/// A boundary treatment and its settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Treatment {
    /// Virtual particles of type I: one line on the contour, taking part in the SPH sums with
    /// the wall's (Dirichlet) values, optionally repelling the fluid (Lennard-Jones).
    VirtualTypeI(VirtualTypeI),
    /// Virtual particles of type II: ghost layers outside the contour, their values imposed
    /// (the paper's) or taken from the fluid (mirrored; Adami et al. 2012's extrapolation).
    #[serde(rename = "virtual_type_ii")]
    VirtualTypeII(VirtualTypeII),
    /// Walls that only exert a force on the fluid, in no SPH sum.
    Repulsive(Repulsive),
    /// Dynamic boundary particles: rows of particles obeying continuity and the equation of
    /// state, their motion prescribed (DBC; mDBC with `density: ghost_node`).
    Dynamic(Dynamic),
    /// Geometric reflection: walls as planes that reflect the particles crossing them, with
    /// mirror images completing the support (optional).
    Geometric(Geometric),
}

/// Lennard-Jones repulsion from wall particles (paper eq. 9, n1 = 12, n2 = 4).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LennardJonesWall {
    /// Cut-off r0 / dx.
    pub r0_dx: f64,
    /// Strength D, m^2/s^2; None: the scene's own scale (the cavity: U^2 of its lid).
    #[serde(default)]
    pub strength: Option<f64>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct VirtualTypeI {
    /// Spacing of the contour particles / dx (0.5: two per spacing, the paper's).
    pub spacing_dx: f64,
    pub lennard_jones: Option<LennardJonesWall>,
    /// Factor on the artificial viscosity between the fluid and the contour particles (0: the
    /// walls drag the fluid only through the laminar viscosity, as a real bed does under
    /// waves; 1: as between fluid particles).
    pub wall_viscosity: f64,
}

impl Default for VirtualTypeI {
    fn default() -> Self {
        VirtualTypeI {
            spacing_dx: 0.5,
            lennard_jones: None,
            wall_viscosity: 1.0,
        }
    }
}

/// Where the ghosts' values come from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GhostValues {
    /// The wall's own values, imposed (the paper's type II: rho0, P = 0 or hydrostatic).
    #[default]
    Imposed,
    /// The fluid's values at the ghost's mirror image across the wall (moving least squares;
    /// antisymmetric temperatures for heat).
    Mirrored,
    /// Adami et al. (2012): the Shepard average of the fluid around the ghost, its velocity
    /// reflected for no slip, its pressure with the hydrostatic correction.
    Adami,
}

impl GhostValues {
    pub fn name(self) -> &'static str {
        match self {
            GhostValues::Imposed => "imposed",
            GhostValues::Mirrored => "mirrored",
            GhostValues::Adami => "adami",
        }
    }
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct VirtualTypeII {
    pub values: GhostValues,
    /// Ghost layers (None: enough to cover the kernel support).
    pub layers: Option<usize>,
    /// Lennard-Jones repulsion from the first ghost layer, a guard against penetration.
    pub lennard_jones: Option<LennardJonesWall>,
    /// `no_slip` (the ghosts' velocity the image's reversed) or `free_slip` (only its normal
    /// part reversed): mirrored ghosts on walls of any angle (free-form scenes).
    pub slip: Slip,
    /// The velocity mirrored ghosts enter continuity with: `ghost` (their own, mirrored) or
    /// `wall` (their wall's, Adami et al. 2012: no divergence from a velocity that varies
    /// along a curved no-slip wall).
    pub continuity: GhostContinuity,
}

/// The force law of a repulsive wall.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RepulsiveLaw {
    /// Lennard-Jones (paper eq. 9).
    #[default]
    LennardJones,
    /// Monaghan & Kos (1999): a force normal to the wall that grows as the particle nears it.
    MonaghanKos,
}

impl RepulsiveLaw {
    /// (in scene files, in words).
    pub fn names(self) -> (&'static str, &'static str) {
        match self {
            RepulsiveLaw::LennardJones => ("lennard_jones", "Lennard-Jones"),
            RepulsiveLaw::MonaghanKos => ("monaghan_kos", "Monaghan-Kos"),
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Repulsive {
    pub law: RepulsiveLaw,
    /// Range / dx.
    pub r0_dx: f64,
    /// Strength, m^2/s^2 (None: the scene's own scale).
    pub strength: Option<f64>,
    /// The walls give back the pressure force of the fluid they take out of each particle's
    /// support, and its share of the continuity sum (sph_systems::boundary::support_deficit);
    /// false: the push alone, which at depth lets the rows by a wall settle into one another
    /// (still water against a 30-degree wall: 0.64 m/s after a damped start with
    /// Lennard-Jones pushes, 0.017 with the wall pressure; `tests/sloped_tank.rs`).
    pub wall_pressure: bool,
}

impl Default for Repulsive {
    /// r0 = dx/2: the push starts where the fluid's first row starts (dx/2 from the walls), so
    /// the water at rest starts without a kick (r0 = dx sends the first row off at ~1e6 m/s^2
    /// with Lennard-Jones: measured, the sloped tank diverges at step 1); the wall pressure on.
    fn default() -> Self {
        Repulsive {
            law: RepulsiveLaw::LennardJones,
            r0_dx: 0.5,
            strength: None,
            wall_pressure: true,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Dynamic {
    /// Rows of boundary particles (2: SPHysics' staggered rows).
    pub layers: usize,
    /// The particles' density: `continuity` (DBC) or `ghost_node` (mDBC: from the fluid at
    /// their mirror images across the wall line).
    pub density: BoundaryDensityModel,
    /// Factor on the artificial viscosity between fluid and boundary particles (DualSPHysics'
    /// ViscoBoundFactor; 0: free slip).
    pub wall_viscosity: f64,
}

impl Default for Dynamic {
    fn default() -> Self {
        Dynamic {
            layers: 2,
            density: BoundaryDensityModel::Continuity,
            wall_viscosity: 1.0,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Geometric {
    /// Coefficient of restitution CR of the reflections (1: elastic, the paper's).
    pub restitution: f64,
    /// Mirror images of the fluid across the walls complete the kernel support there (not in
    /// the paper: without them the support is cut at every wall).
    pub images: bool,
}

impl Default for Geometric {
    fn default() -> Self {
        Geometric {
            restitution: 1.0,
            images: true,
        }
    }
}

impl Treatment {
    /// Whether its wall particles enter continuity with another velocity than their own (then
    /// the continuity rates are computed apart from the momentum pass).
    pub fn wall_continuity(&self) -> bool {
        matches!(self, Treatment::VirtualTypeII(t) if t.continuity == GhostContinuity::Wall)
    }

    /// Whether the treatment holds the fluid to the wall's velocity (no slip): wall particles
    /// that carry it into the viscous sums (type I contours, no-slip type II ghosts, dynamic
    /// rows). Reflection planes (their images' velocity reflected) and repulsive walls let the
    /// fluid slip.
    pub fn no_slip(&self) -> bool {
        match self {
            Treatment::VirtualTypeI(_) | Treatment::Dynamic(_) => true,
            Treatment::VirtualTypeII(t) => t.slip == Slip::NoSlip,
            Treatment::Repulsive(_) | Treatment::Geometric(_) => false,
        }
    }

    /// The factor on the artificial viscosity between the fluid and the wall particles (1
    /// where the treatment has no setting for it).
    pub fn wall_viscosity(&self) -> f64 {
        match self {
            Treatment::Dynamic(d) => d.wall_viscosity,
            Treatment::VirtualTypeI(t) => t.wall_viscosity,
            _ => 1.0,
        }
    }

    /// The treatment's name in scene files.
    pub fn name(&self) -> &'static str {
        match self {
            Treatment::VirtualTypeI(_) => "virtual_type_i",
            Treatment::VirtualTypeII(_) => "virtual_type_ii",
            Treatment::Repulsive(_) => "repulsive",
            Treatment::Dynamic(_) => "dynamic",
            Treatment::Geometric(_) => "geometric",
        }
    }

    /// A short label without spaces or commas, for CSV columns and file names: the name and
    /// what sets the variant apart (`virtual_type_i+lj`, `virtual_type_ii(adami)`,
    /// `dynamic(ghost_node)`).
    pub fn label(&self) -> String {
        match self {
            Treatment::VirtualTypeI(t) if t.lennard_jones.is_some() => "virtual_type_i+lj".into(),
            Treatment::VirtualTypeII(t) => {
                let wall = match t.continuity {
                    GhostContinuity::Wall => "+wall_continuity",
                    GhostContinuity::Ghost => "",
                };
                format!("virtual_type_ii({}){wall}", t.values.name())
            }
            Treatment::Repulsive(t) => {
                let only = if t.wall_pressure { "" } else { "+push_only" };
                format!("repulsive({}){only}", t.law.names().0)
            }
            Treatment::Dynamic(t) if t.density == BoundaryDensityModel::GhostNode => {
                "dynamic(ghost_node)".into()
            }
            t => t.name().into(),
        }
    }

    /// In words, for legends and titles.
    pub fn describe(&self) -> String {
        match self {
            Treatment::VirtualTypeI(t) => match t.lennard_jones {
                Some(_) => "virtual type I with Lennard-Jones repulsion".into(),
                None => "virtual type I particles on the contour".into(),
            },
            Treatment::VirtualTypeII(t) => {
                let wall = match t.continuity {
                    GhostContinuity::Wall => ", the wall's velocity in continuity",
                    GhostContinuity::Ghost => "",
                };
                format!("type II ghost layers, {} values{wall}", t.values.name())
            }
            Treatment::Repulsive(t) => {
                let only = if t.wall_pressure { "" } else { ", push only" };
                format!("repulsive walls ({}{only})", t.law.names().1)
            }
            Treatment::Dynamic(t) => match t.density {
                BoundaryDensityModel::Continuity => "dynamic boundary particles".into(),
                BoundaryDensityModel::GhostNode => "dynamic boundary particles (mDBC)".into(),
            },
            Treatment::Geometric(t) if t.images => "geometric reflection with wall images".into(),
            Treatment::Geometric(_) => "geometric reflection".into(),
        }
    }

    /// The refusal of a treatment a case cannot build yet: (`boundary`, why), naming the
    /// treatment, the case and the treatments it can use.
    pub fn refused(&self, case: &str, serves: &str, why: &str) -> (String, String) {
        (
            "boundary".into(),
            format!(
                "`{}` cannot serve the {case} yet ({why}); it takes {serves}",
                self.name()
            ),
        )
    }

    /// Settings every treatment checks the same way; errors name the field.
    pub fn check(&self) -> Result<(), (String, String)> {
        let lj = |l: &Option<LennardJonesWall>, at: &str| -> Result<(), (String, String)> {
            if let Some(l) = l {
                if !(l.r0_dx > 0.0 && l.r0_dx.is_finite()) {
                    return Err((
                        format!("boundary.{at}.lennard_jones.r0_dx"),
                        format!("must be positive, got {}", l.r0_dx),
                    ));
                }
                if let Some(d) = l.strength {
                    if !(d >= 0.0 && d.is_finite()) {
                        return Err((
                            format!("boundary.{at}.lennard_jones.strength"),
                            format!("must be zero or positive, got {d}"),
                        ));
                    }
                }
            }
            Ok(())
        };
        match self {
            Treatment::VirtualTypeI(t) => {
                if !(t.spacing_dx > 0.05 && t.spacing_dx <= 1.0) {
                    return Err((
                        "boundary.virtual_type_i.spacing_dx".into(),
                        format!("must be in (0.05, 1], got {}", t.spacing_dx),
                    ));
                }
                if !(t.wall_viscosity >= 0.0 && t.wall_viscosity.is_finite()) {
                    return Err((
                        "boundary.virtual_type_i.wall_viscosity".into(),
                        format!("must be zero or positive, got {}", t.wall_viscosity),
                    ));
                }
                lj(&t.lennard_jones, "virtual_type_i")
            }
            Treatment::VirtualTypeII(t) => {
                if t.layers.is_some_and(|n| n == 0 || n > 8) {
                    return Err((
                        "boundary.virtual_type_ii.layers".into(),
                        format!("must be 1 to 8, got {:?}", t.layers),
                    ));
                }
                if t.continuity == GhostContinuity::Wall && t.values != GhostValues::Mirrored {
                    return Err((
                        "boundary.virtual_type_ii.continuity".into(),
                        format!(
                            "`wall` is for mirrored ghosts (`{}` ghosts: not built)",
                            t.values.name()
                        ),
                    ));
                }
                lj(&t.lennard_jones, "virtual_type_ii")
            }
            Treatment::Repulsive(t) => {
                if !(t.r0_dx > 0.0 && t.r0_dx.is_finite()) {
                    return Err((
                        "boundary.repulsive.r0_dx".into(),
                        format!("must be positive, got {}", t.r0_dx),
                    ));
                }
                Ok(())
            }
            Treatment::Dynamic(t) => {
                if t.layers == 0 || t.layers > 8 {
                    return Err((
                        "boundary.dynamic.layers".into(),
                        format!("must be 1 to 8, got {}", t.layers),
                    ));
                }
                if !(t.wall_viscosity >= 0.0 && t.wall_viscosity.is_finite()) {
                    return Err((
                        "boundary.dynamic.wall_viscosity".into(),
                        format!("must be zero or positive, got {}", t.wall_viscosity),
                    ));
                }
                Ok(())
            }
            Treatment::Geometric(t) => {
                if !(0.0..=1.0).contains(&t.restitution) {
                    return Err((
                        "boundary.geometric.restitution".into(),
                        format!("must be in [0, 1] (1: elastic), got {}", t.restitution),
                    ));
                }
                Ok(())
            }
        }
    }
}

/// Every treatment's name and what it is, for `sph list`.
pub const TREATMENTS: [(&str, &str); 5] = [
    (
        "virtual_type_i",
        "particles on the contour in the SPH sums, Dirichlet values, optional Lennard-Jones",
    ),
    (
        "virtual_type_ii",
        "ghost layers outside the contour, values imposed, mirrored or Adami's",
    ),
    (
        "repulsive",
        "walls that only push the fluid (Lennard-Jones, Monaghan-Kos)",
    ),
    (
        "dynamic",
        "rows of boundary particles with continuity (DBC) or ghost-node density (mDBC)",
    ),
    (
        "geometric",
        "reflection planes, optionally with the fluid's mirror images",
    ),
];

#[cfg(test)]
mod tests {
    use super::*;

    fn read(text: &str) -> Result<Treatment, sph_engine::scene::SceneError> {
        sph_engine::scene::parse_ron("x", text)
    }

    #[test]
    fn ron_forms_read_with_their_defaults() {
        let t = read("dynamic(layers: 1)").unwrap();
        assert_eq!(
            t,
            Treatment::Dynamic(Dynamic {
                layers: 1,
                ..Dynamic::default()
            })
        );
        let t = read("geometric()").unwrap();
        assert_eq!(t, Treatment::Geometric(Geometric::default()));
        let t = read("virtual_type_ii(values: adami)").unwrap();
        assert_eq!(t.label(), "virtual_type_ii(adami)");
        assert!(read("dynamic(layer: 1)").is_err());
        let t = read("virtual_type_ii(values: mirrored, continuity: wall)").unwrap();
        assert_eq!(t.label(), "virtual_type_ii(mirrored)+wall_continuity");
        assert!(t.wall_continuity() && t.check().is_ok());
        // Imposed ghosts are at their wall's velocity already: asking for it is a mistake.
        let (field, why) = read("virtual_type_ii(continuity: wall)")
            .unwrap()
            .check()
            .unwrap_err();
        assert_eq!(field, "boundary.virtual_type_ii.continuity");
        assert!(why.contains("mirrored"), "{why}");
    }
}

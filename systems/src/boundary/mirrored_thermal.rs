//! Virtual particles of type II with mirrored (antisymmetric) temperatures: layers of ghosts
//! outside a rectangular contour whose temperature is T_g = 2 T_wall - T_image, with T_image the
//! temperature of the interior particle at the ghost's mirror position. Across the wall the
//! profile is then odd about T_wall, so a kernel sum sees a full support with the right wall
//! value, and the Laplacian is consistent up to the wall (no truncation error).

use crate::boundary::ghost_lattice::{GhostLattice, LatticeGhost};
use crate::neighbours::{NeighbourPlugin, NeighbourState};
use rstar::primitives::GeomWithData;
use rstar::RTree;
use sph_engine::prelude::*;

/// T_ghost = offset + sign * T(particle at `image`). A ghost beyond one wall has sign -1 and
/// offset 2 T_wall; a corner ghost (beyond two walls) is the double reflection, sign +1, with the
/// offsets of the two orders of reflection averaged (they differ where two wall values meet).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TemperatureMirror {
    pub image: DVec2,
    pub offset: f64,
    pub sign: f64,
}

impl Logged for TemperatureMirror {
    const NAME: &'static str = "temperature_mirror";
    const FIELDS: &'static [&'static str] = &[
        "temperature_mirror.image.x",
        "temperature_mirror.image.y",
        "temperature_mirror.offset",
        "temperature_mirror.sign",
    ];
    fn write(&self, out: &mut Vec<f64>) {
        out.extend([self.image.x, self.image.y, self.offset, self.sign]);
    }
    fn read(v: &[f64]) -> Self {
        TemperatureMirror {
            image: DVec2::new(v[0], v[1]),
            offset: v[2],
            sign: v[3],
        }
    }
}

/// Ghost layers around the rectangle [lo, hi] on the interior lattice lo + (i + 1/2) dx.
pub struct MirroredThermalLayers {
    pub lo: DVec2,
    pub hi: DVec2,
    pub dx: f64,
    pub layers: usize,
    /// Wall temperatures: bottom (y = lo.y), right, top, left.
    pub wall_temperature: [f64; 4],
    pub density: f64,
}

impl MirroredThermalLayers {
    /// The lattice the ghosts are placed on.
    pub fn lattice(&self) -> GhostLattice {
        GhostLattice {
            lo: self.lo,
            hi: self.hi,
            dx: self.dx,
            layers: self.layers,
        }
    }

    /// Ghost position and its mirror rule.
    pub fn ghosts(&self) -> Vec<(DVec2, TemperatureMirror)> {
        let lattice = self.lattice();
        let rule = |g: &LatticeGhost| {
            let image = lattice.image(g);
            match (g.beyond_x, g.beyond_y) {
                (Some(side), None) | (None, Some(side)) => TemperatureMirror {
                    image,
                    offset: 2.0 * self.wall_temperature[side as usize],
                    sign: -1.0,
                },
                // Reflect across wall 1 then wall 2: 2 w2 - 2 w1 + T; the other order gives
                // the opposite offset; their mean is 0.
                _ => TemperatureMirror {
                    image,
                    offset: 0.0,
                    sign: 1.0,
                },
            }
        };
        lattice
            .ghosts()
            .iter()
            .map(|g| (g.position, rule(g)))
            .collect()
    }
}

/// Sets ghost temperatures from their images each step (BoundaryPre).
pub struct MirrorTemperatures {
    /// (ghost frame index, image frame index, rule), resolved at start.
    links: Vec<(usize, usize, TemperatureMirror)>,
    version: Option<u64>,
    temps: Vec<Temperature>,
}

impl MirrorTemperatures {
    fn resolve(&mut self, world: &World, ns: &NeighbourState) -> SimResult<()> {
        let frame = &ns.frame;
        let rules = frame.gather(
            world,
            TemperatureMirror {
                image: DVec2::NAN,
                offset: 0.0,
                sign: 0.0,
            },
        );
        let is_ghost = frame.mask::<TemperatureMirror>(world);
        let has_t = frame.mask::<Temperature>(world);
        let tree = RTree::bulk_load(
            (0..frame.len())
                .filter(|&i| has_t[i] && !is_ghost[i])
                .map(|i| GeomWithData::new(frame.positions[i].to_array(), i))
                .collect(),
        );
        self.links.clear();
        for g in (0..frame.len()).filter(|&i| is_ghost[i]) {
            let rule = rules[g];
            let near = tree
                .nearest_neighbor(rule.image.to_array())
                .ok_or_else(|| {
                    SimError::config(
                        "temperature_mirror",
                        "mirrored ghosts need interior particles with a temperature",
                    )
                })?;
            let d = (DVec2::from_array(*near.geom()) - rule.image).length();
            let scale = frame.positions[g].length().max(1.0);
            if d > 1e-9 * scale {
                return Err(SimError::config(
                    "temperature_mirror",
                    format!(
                        "ghost (particle id {}) at {:?}: no interior particle at its image {:?} (nearest is {d:e} m away); \
                         mirrored layers need the interior on the same lattice",
                        frame.id(g),
                        frame.positions[g],
                        rule.image
                    ),
                ));
            }
            self.links.push((g, near.data, rule));
        }
        self.version = Some(ns.version);
        Ok(())
    }
}

impl System for MirrorTemperatures {
    fn name(&self) -> &str {
        "mirror_temperatures"
    }
    /// The particle at each ghost's image.
    fn neighbourhood(&self, world: &World, _: &Resources) -> Neighbourhood {
        Neighbourhood::Sums {
            beyond: crate::reach::farthest::<TemperatureMirror>(world, |_, m| m.image),
        }
    }
    fn start(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        self.resolve(world, res.expect::<NeighbourState>())?;
        self.run(world, res)
    }
    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        let ns = res.expect::<NeighbourState>();
        if self.version != Some(ns.version) {
            self.resolve(world, ns)?;
        }
        ns.frame
            .gather_into(world, &mut self.temps, Temperature(0.0));
        for &(g, img, rule) in &self.links {
            self.temps[g] = Temperature(rule.offset + rule.sign * self.temps[img].0);
        }
        ns.frame.scatter(world, &self.temps);
        Ok(())
    }
}

impl Plugin for MirroredThermalLayers {
    fn name(&self) -> &str {
        "mirrored_type_ii"
    }
    fn requires(&self) -> Vec<Requirement> {
        // The ghosts find their images through the neighbour frame.
        vec![Requirement::Plugin(NeighbourPlugin::NAME)]
    }
    fn build(&self, sim: &mut Simulation) -> SimResult<()> {
        self.lattice().check("mirrored layers")?;
        sim.registry_mut().register::<TemperatureMirror>();
        crate::boundary::walls::show_walls(
            sim,
            "walls",
            &crate::boundary::walls::rect_walls(self.lo, self.hi, [true; 4]),
        );
        let mass = Mass(self.dx * self.dx * self.density);
        for (p, rule) in self.ghosts() {
            sim.world.spawn((
                VirtualTypeII,
                Position(p),
                mass,
                Density(self.density),
                Temperature(rule.offset),
                rule,
            ));
        }
        sim.add_system(
            Stage::BoundaryPre,
            MirrorTemperatures {
                links: Vec::new(),
                version: None,
                temps: Vec::new(),
            },
        );
        Ok(())
    }
}

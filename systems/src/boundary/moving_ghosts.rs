//! Mirrored ghosts of a moving wall (a piston, a flap, a sliding lid): the ghosts move with the
//! wall ([`PrescribedMotion`], as any moving wall particle), and so do their images, which stay
//! their mirrors across the moved wall because the motion is rigid. The values are taken
//! relative to the wall: with v_w(x) the wall's velocity at x,
//!
//!   no slip:    v_g = v_w(x_g) - (v_i - v_w(x_i))      (= 2 v_w - v_i at the wall point)
//!   free slip:  v_g = v_w(x_g) + R_n (v_i - v_w(x_i))   (R_n: reflection across the moved wall)
//!   pressure:   P_g = P_i + rho_i (g - a_w) . (x_g - x_i)
//!
//! a_w the wall's acceleration at the wall point between ghost and image: next to an
//! accelerating piston the fluid's pressure gradient supplies rho a_w besides rho g (Adami et
//! al. 2012, eq. 27).

use crate::boundary::motion::{pass_end_time, Motions, PrescribedMotion};
use crate::boundary::virtual_type_ii::{GhostMirror, GhostNormal};
use sph_engine::prelude::*;

/// Where a moving ghost's image and normal rest, and the wall's motion at the ghost, at the
/// image and at the wall point between them, as [`MoveGhostImages`] last placed them.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MovingImage {
    pub rest_image: DVec2,
    /// The rest normal of the wall it is reflected across (zero: none, no free slip).
    pub rest_normal: DVec2,
    pub ghost_velocity: DVec2,
    pub image_velocity: DVec2,
    pub acceleration: DVec2,
}

impl Logged for MovingImage {
    const NAME: &'static str = "moving_image";
    const FIELDS: &'static [&'static str] = &[
        "moving_image.rest_image.x",
        "moving_image.rest_image.y",
        "moving_image.rest_normal.x",
        "moving_image.rest_normal.y",
        "moving_image.ghost_velocity.x",
        "moving_image.ghost_velocity.y",
        "moving_image.image_velocity.x",
        "moving_image.image_velocity.y",
        "moving_image.acceleration.x",
        "moving_image.acceleration.y",
    ];
    fn write(&self, out: &mut Vec<f64>) {
        for v in [
            self.rest_image,
            self.rest_normal,
            self.ghost_velocity,
            self.image_velocity,
            self.acceleration,
        ] {
            out.extend([v.x, v.y]);
        }
    }
    fn read(v: &[f64]) -> Self {
        let at = |i: usize| DVec2::new(v[2 * i], v[2 * i + 1]);
        MovingImage {
            rest_image: at(0),
            rest_normal: at(1),
            ghost_velocity: at(2),
            image_velocity: at(3),
            acceleration: at(4),
        }
    }
}

impl MovingImage {
    /// The ghost's velocity from its image's, `velocity_sign` and (free slip) the moved
    /// normal, relative to the wall.
    pub fn ghost_velocity(&self, v_image: DVec2, sign: f64, normal: Option<DVec2>) -> DVec2 {
        let rel = (v_image - self.image_velocity) * sign;
        let rel = match normal {
            Some(n) => rel - 2.0 * rel.dot(n) * n,
            None => rel,
        };
        self.ghost_velocity + rel
    }
}

/// Present once [`MoveGhostImages`] is installed.
struct Installed;

/// Registers [`MovingImage`] and adds the system that moves the images, once per simulation.
pub(crate) fn install(sim: &mut Simulation) {
    sim.registry_mut().register::<MovingImage>();
    if sim.resources.get::<Installed>().is_none() {
        sim.resources.insert(Installed);
        sim.add_system(Stage::Integrate, MoveGhostImages);
    }
}

/// Places every moving ghost's image (and normal) where the motion has it at the end of the
/// current pass, where [`crate::boundary::motion::MoveBoundaries`] places the ghost, and keeps
/// the wall's velocities and acceleration there for the mirroring.
pub struct MoveGhostImages;

impl System for MoveGhostImages {
    fn name(&self) -> &str {
        "move_ghost_images"
    }
    fn neighbourhood(&self, _: &World, _: &Resources) -> Neighbourhood {
        Neighbourhood::Own
    }
    fn start(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        place(world, res, res.expect::<Clock>().time);
        Ok(())
    }
    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        place(world, res, pass_end_time(res));
        Ok(())
    }
}

fn place(world: &mut World, res: &Resources, t: f64) {
    let motions = &res.expect::<Motions>().0;
    for (mirror, moving, m, normal) in world.query_mut::<(
        &mut GhostMirror,
        &mut MovingImage,
        &PrescribedMotion,
        Option<&mut GhostNormal>,
    )>() {
        // A motion index beyond the list is refused by MoveBoundaries, in the same stage.
        let Some(motion) = motions.get(m.motion as usize) else {
            continue;
        };
        let wall_point = 0.5 * (m.rest + moving.rest_image);
        let (image, image_velocity) = motion.at(moving.rest_image, t);
        mirror.image = image;
        moving.image_velocity = image_velocity;
        moving.ghost_velocity = motion.at(m.rest, t).1;
        moving.acceleration = motion.acceleration(wall_point, t);
        if let Some(n) = normal {
            let base = motion.at(wall_point, t).0;
            n.0 = (motion.at(wall_point + moving.rest_normal, t).0 - base).normalize();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Relative to the wall: fluid moving with the wall gives ghosts moving with it (no slip
    /// and free slip alike); relative to it, no slip reverses the fluid's velocity and free
    /// slip its normal part only.
    #[test]
    fn ghost_velocities_are_taken_relative_to_the_wall() {
        let wall = DVec2::new(0.3, -0.1);
        let m = MovingImage {
            ghost_velocity: wall,
            image_velocity: wall,
            ..MovingImage::default()
        };
        let n = DVec2::new(0.6, 0.8);
        assert_eq!(m.ghost_velocity(wall, -1.0, None), wall);
        assert!((m.ghost_velocity(wall, 1.0, Some(n)) - wall).length() < 1e-15);
        let (tangential, normal) = (n.perp() * 0.5, n * 0.2);
        let v = wall + tangential + normal;
        let no_slip = m.ghost_velocity(v, -1.0, None);
        assert!((no_slip - (wall - tangential - normal)).length() < 1e-15);
        let free_slip = m.ghost_velocity(v, 1.0, Some(n));
        assert!((free_slip - (wall + tangential - normal)).length() < 1e-15);
    }
}

//! How far a system's fit reads past the particle it writes, for
//! [`System::neighbourhood`](sph_engine::schedule::System::neighbourhood): a ghost, a ghost
//! node or a buffer takes its values from the fluid about a point away from itself, and a
//! distributed run must hold the copies round that point too.

use sph_engine::prelude::*;

/// The largest distance from a particle with `C` to the point `at` names for it (0 where
/// there is none).
pub fn farthest<C: hecs::Component>(world: &World, at: impl Fn(DVec2, &C) -> DVec2) -> f64 {
    world
        .query::<(&Position, &C)>()
        .iter()
        .map(|(x, c)| (at(x.0, c) - x.0).length())
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Clone, Copy)]
    struct Image(DVec2);

    #[test]
    fn the_farthest_image_is_found() {
        let mut world = World::new();
        world.spawn((Position(DVec2::ZERO), Image(DVec2::new(0.0, 0.3))));
        world.spawn((Position(DVec2::ONE), Image(DVec2::new(1.0, 1.5))));
        world.spawn((Position(DVec2::ONE),));
        assert_eq!(farthest::<Image>(&world, |_, c| c.0), 0.5);
        assert_eq!(farthest::<Image>(&World::new(), |_, c| c.0), 0.0);
    }
}

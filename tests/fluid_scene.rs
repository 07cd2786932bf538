//! Free-form fluid scenes (`case: fluid(...)`): the example that restates the built-in dam break
//! gives the same states bit for bit (both wall treatments), the scene checks refuse blocks
//! outside the domain or inside a wall, and the obstacle example runs without leaks.

mod common;
use common::fluid_example as example;
use sph_cases::dam_break::{self, Boundary};
use sph_cases::fluid_scene::{self, FluidScene};
use sph_cases::treatment::Treatment;
use sph_engine::prelude::*;

/// Position, velocity and density of every particle, in world order.
fn state(sim: &Simulation) -> Vec<(DVec2, DVec2, f64)> {
    sim.world
        .query::<(&Position, &Velocity, &Density)>()
        .iter()
        .map(|(x, v, r)| (x.0, v.0, r.0))
        .collect()
}

fn run_steps(mut sim: Simulation, steps: usize) -> Simulation {
    sim.start().unwrap();
    for _ in 0..steps {
        sim.step().unwrap();
    }
    sim.finish().unwrap();
    sim
}

/// The free-form restatement of the dam break is the same simulation: a user's scene goes
/// through the same systems as the showcase, so what is validated there holds here. Compared
/// after 300 steps through the collapse at dx = 8 cm: any difference in particles, walls,
/// masses, initial density or settings shows as a difference in the state's bits.
#[test]
fn the_example_dam_break_is_the_built_in_one_bit_for_bit() {
    let builtin = sph_cases::load::<sph_cases::dam_break::DamBreak>("dam-break", &[]).unwrap();
    let mut db = builtin.case.clone();
    db.snapshot_times.clear();
    for boundary in [Boundary::Geometric, Boundary::Dynamic] {
        let mut db = db.with_walls(boundary);
        db.dx = 0.08;
        let (scene, mut p) = example("dam-break.ron", &[("dx", "0.08")]);
        p.boundary = db.boundary.clone();
        let dt = if boundary == Boundary::Dynamic {
            // The built-in dynamic treatment: open tank, symplectic, adaptive up to 1 ms (the
            // `auto` stepping of both scenes, at a largest step of 1 ms).
            p.walls = vec![fluid_scene::Wall {
                points: vec![(0.0, 4.0), (0.0, 0.0), (4.0, 0.0), (4.0, 4.0)],
                closed: false,
                motion: Default::default(),
                name: None,
            }];
            p.fluid.integrator = db.fluid.integrator;
            p.fluid.time_step = db.fluid.time_step;
            1e-3
        } else {
            scene.dt
        };
        let a = run_steps(dam_break::build(&db, dt, 10).unwrap(), 300);
        let b = run_steps(fluid_scene::build(&p, dt, 10).unwrap(), 300);
        let (sa, sb) = (state(&a), state(&b));
        assert_eq!(sa.len(), sb.len(), "{boundary:?}: particle counts");
        assert!(a.clock().time > 0.02, "{boundary:?}: the runs moved");
        for (i, (x, y)) in sa.iter().zip(&sb).enumerate() {
            assert!(
                x.0.to_array().map(f64::to_bits) == y.0.to_array().map(f64::to_bits)
                    && x.1.to_array().map(f64::to_bits) == y.1.to_array().map(f64::to_bits)
                    && x.2.to_bits() == y.2.to_bits(),
                "{boundary:?}: particle {i} differs: {x:?} vs {y:?}"
            );
        }
        assert_eq!(a.clock().time.to_bits(), b.clock().time.to_bits());
    }
}

fn refused(p: &FluidScene) -> (String, String) {
    p.check().expect_err("the scene must be refused")
}

#[test]
fn blocks_outside_the_domain_or_in_a_wall_are_refused() {
    let (_, base) = example("dam-break-obstacle.ron", &[]);
    // A block reaching past the domain's right edge.
    let mut p = base.clone();
    p.blocks.push(fluid_scene::Block {
        min: (0.5, 0.1),
        max: (0.7, 0.2),
        velocity: (0.0, 0.0),
        clip: false,
        polygon: Vec::new(),
        conform: 0,
    });
    let (field, msg) = refused(&p);
    assert_eq!(field, "blocks[1].min");
    assert!(msg.contains("not inside the domain"), "{msg}");
    // A block over the obstacle on the floor: its particles sit inside the obstacle.
    let mut p = base.clone();
    p.blocks.push(fluid_scene::Block {
        min: (0.28, 0.0),
        max: (0.33, 0.02),
        velocity: (0.0, 0.0),
        clip: false,
        polygon: Vec::new(),
        conform: 0,
    });
    let (field, msg) = refused(&p);
    assert_eq!(field, "blocks[1].min");
    assert!(msg.contains("far side of walls[0]"), "{msg}");
    // A block whose first column would sit closer than dx/2 to the obstacle's right side.
    let mut p = base.clone();
    p.blocks.push(fluid_scene::Block {
        min: (0.315, 0.0),
        max: (0.4, 0.04),
        velocity: (0.0, 0.0),
        clip: false,
        polygon: Vec::new(),
        conform: 0,
    });
    let (field, msg) = refused(&p);
    assert_eq!(field, "blocks[1].min");
    assert!(msg.contains("closer than dx/2"), "{msg}");
    // The same block moved right by dx/4 fits (the check is not simply refusing everything).
    p.blocks[1].min.0 = 0.316;
    assert!(p.check().is_ok(), "{:?}", p.check());
    // A wall drawn clockwise round the tank puts the fluid on its far side.
    let mut p = base.clone();
    p.walls[0].points.reverse();
    let (_, msg) = refused(&p);
    assert!(msg.contains("far side"), "{msg}");
    // A wall piece of zero length.
    let mut p = base;
    p.walls[0].points.insert(1, (0.0, 1.0));
    let (field, _) = refused(&p);
    assert_eq!(field, "walls[0].points[1]");
}

/// The obstacle example through the impact on the block (0.25 s, dx = 8 mm to keep it short):
/// the fluid stays inside the tank (dynamic walls hold it at every step), mass is exact.
#[test]
fn the_obstacle_example_holds_its_water() {
    let (scene, p) = example("dam-break-obstacle.ron", &[("dx", "0.008")]);
    let mut sim = fluid_scene::build(&p, scene.dt, scene.stats_every).unwrap();
    sim.start().unwrap();
    let m0 = fluid_scene::figures(&sim.world, p.domain(), DVec2::new(0.0, -9.81)).mass;
    let mut outside = 0;
    while sim.clock().time < 0.25 {
        sim.step().unwrap();
        outside = outside.max(fluid_scene::figures(&sim.world, p.domain(), DVec2::ZERO).outside);
    }
    sim.finish().unwrap();
    let f = fluid_scene::figures(&sim.world, p.domain(), DVec2::ZERO);
    assert_eq!(outside, 0, "fluid left the tank");
    assert_eq!(f.mass, m0);
    // By 0.25 s the surge has passed the block (x > 0.316 m).
    let front = sim
        .world
        .query::<(&Position, &Fluid)>()
        .iter()
        .map(|(x, _)| x.0.x)
        .fold(0.0f64, f64::max);
    assert!(front > 0.316, "front at {front} m");
}

/// Moving walls and gauges are checked with the rest: a moving wall needs dynamic walls, a
/// piston's period must be positive, a gauge must lie in the domain, ghost-node walls need
/// dynamic walls; each error names its field.
#[test]
fn bad_motions_and_gauges_are_refused() {
    use sph_systems::boundary::motion::Motion;
    let (_, base) = example("piston-wavemaker.ron", &[]);
    assert!(base.check().is_ok(), "{:?}", base.check());
    let mut p = base.clone();
    let Motion::Piston { ref mut period, .. } = p.walls[0].motion else {
        panic!("the example's first wall is a piston")
    };
    *period = 0.0;
    assert_eq!(refused(&p).0, "walls[0].motion.period");
    let mut p = base.clone();
    p.gauges[1].x = 7.0;
    assert_eq!(refused(&p).0, "gauges[1].x");
    // Every treatment's walls move; a variant the free-form walls cannot build is refused by
    // its field.
    for moving in [
        Treatment::Geometric(Default::default()),
        Treatment::Repulsive(Default::default()),
        Treatment::VirtualTypeII(Default::default()),
    ] {
        let mut p = base.clone();
        p.boundary = moving;
        assert!(p.check().is_ok(), "{:?}", p.check());
    }
    let mut p = base;
    p.boundary = Treatment::VirtualTypeII(sph_cases::treatment::VirtualTypeII {
        values: sph_cases::treatment::GhostValues::Adami,
        ..Default::default()
    });
    let (field, msg) = refused(&p);
    assert_eq!(field, "boundary.virtual_type_ii.values");
    assert!(msg.contains("`adami`"), "{msg}");
}

/// A block clipped by the walls (`clip: true`) fills only the fluid side: the waves-on-a-beach
/// example, water 0.1 m deep over a flume whose floor turns into a 1:5 beach at x = 1 m. Every particle starts on the fluid side
/// and at least dx/2 from every wall; their count is the water's area over dx^2 (0.125 m^2 less
/// the dx/2 strip along the beach, 0.0026 m^2: 1224.5; measured 1225) to 2 %; without `clip` the same
/// scene is refused, naming the block. Run 0.3 s as the piston example (it makes its waves): no
/// fluid leaves the flume or gets under the beach, mass exact.
#[test]
fn a_clipped_block_fills_water_over_a_beach() {
    use sph_systems::boundary::motion::Motion;
    let (scene, p) = example("waves-on-a-beach.ron", &[]);
    assert!(p.blocks[0].clip);
    assert!(p.check().is_ok(), "{:?}", p.check());
    let particles = p.particles();
    let beach = sph_systems::boundary::walls::Segment::new(
        glam::DVec2::new(1.0, 0.0),
        glam::DVec2::new(2.0, 0.2),
    );
    for (_, x) in &particles {
        assert!(beach.side(*x) >= 0.0, "{x:?} under the beach");
        for (_, s) in p.segments() {
            assert!(
                s.distance(*x) >= 0.5 * p.dx - 1e-12,
                "{x:?} too close to a wall"
            );
        }
    }
    let expected = (0.125 - 0.5 * p.dx * (0.5f64.powi(2) + 0.1f64.powi(2)).sqrt()) / (p.dx * p.dx);
    let n = particles.len() as f64;
    assert!(
        (n / expected - 1.0).abs() < 0.02,
        "{n} particles, {expected} expected"
    );
    let mut refused = p.clone();
    refused.blocks[0].clip = false;
    let (field, msg) = refused.check().expect_err("the beach cuts the block");
    assert_eq!(field, "blocks[0].min");
    assert!(msg.contains("clip: true"), "{msg}");
    assert!(matches!(p.walls[0].motion, Motion::Piston { .. }));
    let mut sim = fluid_scene::build(&p, scene.dt, 100).unwrap();
    sim.start().unwrap();
    let m0 = fluid_scene::figures(&sim.world, p.domain(), DVec2::ZERO).mass;
    while sim.clock().time < 0.3 {
        sim.step().unwrap();
        let f = fluid_scene::figures(&sim.world, p.domain(), DVec2::ZERO);
        assert_eq!(
            f.outside,
            0,
            "fluid left the flume at t = {}",
            sim.clock().time
        );
    }
    let under = sim
        .world
        .query::<(&Position, &Fluid)>()
        .iter()
        .filter(|(x, _)| beach.side(x.0) < 0.0 && x.0.x > 1.0)
        .count();
    assert_eq!(under, 0, "fluid under the beach");
    assert_eq!(
        fluid_scene::figures(&sim.world, p.domain(), DVec2::ZERO).mass,
        m0
    );
}

/// Rows laid along the beach (`conform: 2`) fill the gap the clipped lattice leaves there:
/// the same example holds the water's whole area, 0.125 m^2 over dx^2 = 1250 particles, to 0.5 %
/// (the lattice alone holds 2 % less: the test above), every particle on the fluid side, at
/// least dx/2 from every wall and from every other particle; `conform` without `clip` is
/// refused by name.
#[test]
fn conforming_rows_fill_the_gap_along_a_beach() {
    let (_, mut p) = example("waves-on-a-beach.ron", &[]);
    p.blocks[0].conform = 2;
    p.check().unwrap();
    let particles = p.particles();
    let dx = p.dx;
    let beach = sph_systems::boundary::walls::Segment::new(
        glam::DVec2::new(1.0, 0.0),
        glam::DVec2::new(2.0, 0.2),
    );
    for (k, (_, x)) in particles.iter().enumerate() {
        assert!(beach.side(*x) >= 0.0, "{x:?} under the beach");
        for (_, s) in p.segments() {
            assert!(
                s.distance(*x) >= 0.5 * dx - 1e-12,
                "{x:?} too close to a wall"
            );
        }
        for (_, y) in &particles[k + 1..] {
            assert!(
                x.distance(*y) >= 0.5 * dx - 1e-12,
                "{x:?} and {y:?} overlap"
            );
        }
    }
    let expected = 0.125 / (dx * dx);
    let n = particles.len() as f64;
    assert!(
        (n / expected - 1.0).abs() < 0.005,
        "{n} particles, {expected} expected"
    );
    p.blocks[0].clip = false;
    let (field, _) = p.check().expect_err("conform without clip");
    assert_eq!(field, "blocks[0].conform");
}

/// A fluid block of any shape: a triangle of water (a wedge against the left wall of the
/// obstacle example's tank) keeps the lattice points inside it and only those, as many as its
/// area holds (within the perimeter's half-row, 3 % here), with the hydrostatic start measured
/// from its apex; a polygon of two vertices is refused by name.
#[test]
fn a_polygon_block_fills_only_its_polygon() {
    let (_, base) = example("dam-break-obstacle.ron", &[]);
    let mut p = base.clone();
    let dx = p.dx;
    let (w, h) = (0.2, 0.16);
    p.blocks = vec![fluid_scene::Block {
        min: (0.0, 0.0),
        max: (w, h),
        velocity: (0.0, 0.0),
        clip: false,
        polygon: vec![(0.0, 0.0), (w, 0.0), (0.0, h)],
        conform: 0,
    }];
    p.check().unwrap();
    let particles = p.particles();
    for (_, x) in &particles {
        assert!(x.x / w + x.y / h <= 1.0, "{x:?} outside the triangle");
    }
    let expected = 0.5 * w * h / (dx * dx);
    let n = particles.len() as f64;
    assert!(
        (n / expected - 1.0).abs() < 0.03,
        "{n} particles, {expected} expected"
    );
    let mut bad = p.clone();
    bad.blocks[0].polygon.truncate(2);
    let (field, _) = bad.check().expect_err("two vertices");
    assert_eq!(field, "blocks[0].polygon");
}

/// The contour particles of `virtual_type_i` take the factor on the artificial viscosity at the
/// walls, as dynamic walls do (the pair sums apply it between fluid and any wall particle:
/// tests/dam_break.rs measures its effect); a negative one is refused by name.
#[test]
fn type_i_walls_take_a_wall_viscosity_factor() {
    use sph_cases::treatment::VirtualTypeI;
    let (_, mut p) = example("waves-on-a-beach.ron", &[]);
    p.boundary = Treatment::VirtualTypeI(VirtualTypeI::default());
    assert_eq!(p.fluid_params().wall_viscosity, 1.0);
    p.boundary = Treatment::VirtualTypeI(VirtualTypeI {
        wall_viscosity: 0.25,
        ..VirtualTypeI::default()
    });
    p.check().unwrap();
    assert_eq!(p.fluid_params().wall_viscosity, 0.25);
    p.boundary = Treatment::VirtualTypeI(VirtualTypeI {
        wall_viscosity: -1.0,
        ..VirtualTypeI::default()
    });
    let (field, _) = p.check().unwrap_err();
    assert_eq!(field, "boundary.virtual_type_i.wall_viscosity");
}

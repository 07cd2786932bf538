//! Boundary treatments: how a scene's walls, contours and open sides act on the fluid (or the
//! conducting plate). Each treatment is a plugin that spawns its particles (if any) and adds its
//! systems; the physics they act through (continuity, momentum, heat) lives outside this module.
//!
//! | treatment | module | walls are |
//! |---|---|---|
//! | virtual particles of type I | [`virtual_type_i`] | particles on the contour with imposed values |
//! | virtual particles of type II | [`virtual_type_ii`] | ghost layers, values imposed or mirrored |
//! | ghost layers along any walls | [`ghost_layers`], [`moving_ghosts`] | type II ghost rows outside segments, corners filled, fixed or moving |
//! | mirrored thermal layers | [`mirrored_thermal`] | ghost layers with antisymmetric temperatures |
//! | no-slip walls (Adami) | [`no_slip_walls`] | ghost layers with extrapolated values |
//! | Lennard-Jones repulsion | [`lennard_jones`] | particles that only push |
//! | repulsive walls | [`repulsive_walls`] | lines that only push (Lennard-Jones, Monaghan-Kos) |
//! | dynamic boundary (DBC, mDBC) | [`dynamic_boundary`], [`ghost_node_density`] | particles with the fluid's equations, fixed or moving |
//! | geometric reflection | [`geometric_reflection`], [`wall_images`] | planes that reflect paths (and mirror the fluid) |
//! | periodic sides | [`periodic`] | none: the domain wraps |
//!
//! Shared by several treatments: the wall geometry ([`walls`]; curves laid by arc length,
//! [`chains`]), the ghost lattice outside a
//! rectangle ([`ghost_lattice`]), fits of the fluid at a point ([`mls`]) and prescribed wall
//! motion ([`motion`], which moves boundary particles only).

pub mod chains;
pub mod dynamic_boundary;
pub mod geometric_reflection;
pub mod ghost_lattice;
pub mod ghost_layers;
pub mod ghost_node_density;
pub mod lennard_jones;
pub mod mirrored_thermal;
pub mod mls;
pub mod motion;
pub mod moving_ghosts;
pub mod no_slip_walls;
pub mod periodic;
pub mod repulsive_walls;
pub mod support_deficit;
pub mod virtual_type_i;
pub mod virtual_type_ii;
pub mod wall_images;
pub mod walls;

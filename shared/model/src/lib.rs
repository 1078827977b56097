//! frictiond's model of the robot and of its configuration: the configuration schema, its
//! loading and every rule it must satisfy, the coupling transforms and the rigid-body dynamics
//! that the controller and the simulator share. Pure and allocation-free after construction.

pub mod chain;
pub mod config;
pub mod contact;
pub mod coupling;
pub mod dh;
pub mod dynamics;
pub mod inertial;
pub mod momentum;
pub mod robot;
pub mod splitmix;
pub mod trig;
pub mod urdf;
pub mod vector;

//! Boundaries: rigid straight walls with prescribed motion or servo control, and the flexible
//! membrane that applies σ3 directly to the outermost particles through their external force
//! and torque.
mod membrane;
mod wall;
pub use membrane::{inside_polygon, polygon_area_centroid, Membrane, MembraneParams, Node};
pub use wall::{AxisControl, Wall};

//! Wall-based stresses of a four-wall specimen (Tong et al. 2013 §2.3; docs/theory.md §0, §5.3).
//!
//! Wall order in every specimen world: [`BOTTOM`], [`TOP`], [`LEFT`], [`RIGHT`], normals into
//! the specimen. With H = y_top − y_bottom and W = x_right − x_left (per unit thickness):
//! σ1 = ½(F_top + F_bottom)/W, σ3 = ½(F_left + F_right)/H, compression positive.

use crate::World;

/// Index of the bottom wall (normal +y).
pub const BOTTOM: usize = 0;
/// Index of the top wall (normal −y).
pub const TOP: usize = 1;
/// Index of the left wall (normal +x).
pub const LEFT: usize = 2;
/// Index of the right wall (normal −x).
pub const RIGHT: usize = 3;

/// The stresses and dimensions read from the four walls.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct WallStresses {
    /// Specimen width W (m).
    pub width: f64,
    /// Specimen height H (m).
    pub height: f64,
    /// Normal stress on each wall (Pa): bottom, top, left, right (force / side length).
    pub wall: [f64; 4],
    /// Axial (vertical) stress σ1 = mean of bottom and top (Pa).
    pub sigma1: f64,
    /// Lateral stress σ3 = mean of left and right (Pa).
    pub sigma3: f64,
}

impl WallStresses {
    /// Read a four-wall world.
    pub fn of(world: &World) -> WallStresses {
        let w = &world.walls;
        let width = w[RIGHT].point.x - w[LEFT].point.x;
        let height = w[TOP].point.y - w[BOTTOM].point.y;
        let wall = [
            w[BOTTOM].normal_force() / width,
            w[TOP].normal_force() / width,
            w[LEFT].normal_force() / height,
            w[RIGHT].normal_force() / height,
        ];
        WallStresses {
            width,
            height,
            wall,
            sigma1: 0.5 * (wall[0] + wall[1]),
            sigma3: 0.5 * (wall[2] + wall[3]),
        }
    }

    /// Area enclosed by the walls (m² per unit thickness).
    pub fn area(&self) -> f64 {
        self.width * self.height
    }
}

/// Mobilised friction angle φ = asin((R − 1)/(R + 1)) of a stress ratio R = σ1/σ3 (rad).
pub fn friction_angle(stress_ratio: f64) -> f64 {
    ((stress_ratio - 1.0) / (stress_ratio + 1.0)).asin()
}

//! Unit conversions at the SDK boundary: the SDK's poses come in degrees and millimetres,
//! everything in the graph is radians and metres.

use arm_model::ARM_DOF;

pub fn deg_to_rad(deg: f64) -> f64 {
    deg.to_radians()
}

pub fn rad_to_deg(rad: f64) -> f64 {
    rad.to_degrees()
}

pub fn mm_to_m(mm: f64) -> f64 {
    mm * 1e-3
}

pub fn joints_deg_to_rad(deg: &[f64; ARM_DOF]) -> [f64; ARM_DOF] {
    deg.map(deg_to_rad)
}

/// get_current_pose's TCP (x, y, z in mm; a, b, c in degrees) as metres and radians.
pub fn tcp_mm_deg_to_si(p: &[f64; 6]) -> [f64; 6] {
    [
        mm_to_m(p[0]),
        mm_to_m(p[1]),
        mm_to_m(p[2]),
        deg_to_rad(p[3]),
        deg_to_rad(p[4]),
        deg_to_rad(p[5]),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn conversions() {
        assert!((deg_to_rad(180.0) - std::f64::consts::PI).abs() < 1e-12);
        assert!((rad_to_deg(std::f64::consts::FRAC_PI_2) - 90.0).abs() < 1e-12);
        let si = tcp_mm_deg_to_si(&[810.0, 194.6, 54.7, 90.0, 0.0, -180.0]);
        assert!((si[0] - 0.81).abs() < 1e-12 && (si[2] - 0.0547).abs() < 1e-12);
        assert!((si[5] + std::f64::consts::PI).abs() < 1e-12);
    }
}

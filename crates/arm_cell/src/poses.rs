//! Named arm configurations of the cell.

use arm_model::JointVector;

/// The home configuration: the tool points straight down, the TCP 0.35 m above the table
/// top at (0.40, 0.0) — above the middle of the default scene's work area and well inside
/// every joint limit. It is on the elbow-up IK branch (upper arm raised past vertical,
/// forearm reaching forward and down): IK seeded from here keeps the elbow high above the
/// table, where the elbow-down branch would drive the upper arm into it.
#[allow(clippy::approx_constant)] // IK's −1.5708 for joint5, not a use of π/2
pub const HOME: JointVector = [-0.3134, 1.8716, -1.9695, 1.6686, -1.5708, -0.2696];

/// Where [`HOME`] puts the tool centre point (m, base frame), for planners that work in
/// Cartesian space without the arm's kinematics.
pub const HOME_TCP: [f64; 3] = [0.40, 0.0, 0.35];

#[cfg(test)]
mod tests {
    use super::*;
    use arm_model::{ArmKinematics, RobotModel};

    #[test]
    fn home_tcp_is_where_home_puts_the_tool() {
        let urdf =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/urdf/gbt_c5a.urdf");
        let model = RobotModel::from_urdf_file(urdf).unwrap();
        let tcp = ArmKinematics::new(&model).tcp_position(&HOME);
        for i in 0..3 {
            assert!((tcp[i] - HOME_TCP[i]).abs() < 1e-3, "{tcp} vs {HOME_TCP:?}");
        }
    }
}

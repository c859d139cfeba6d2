//! rapier's multibody and the nalgebra model agree on forward kinematics.

mod common;

use arm_cell::Scene;

#[test]
fn rapier_and_nalgebra_agree_on_tcp_and_flange_poses() {
    let k = common::kinematics();
    let mut world = common::world_with(&Scene::default(), Default::default());
    let mut rng = common::Rng(2024);
    let (mut worst_pos, mut worst_rot) = (0.0f64, 0.0f64);
    for n in 0..100 {
        let q = rng.configuration(&k);
        world.reset(&q).unwrap();
        // Read back what rapier holds (f32), so the comparison is of FK, not of rounding q.
        let q_rapier = world.joint_positions();
        assert!(common::max_abs_diff(&q, &q_rapier) < 1e-6, "sample {n}");
        let want = k.forward(&q_rapier);
        for (got, want) in [
            (world.tcp_pose(), want.tcp),
            (world.flange_pose(), want.flange),
        ] {
            let dp = (got.translation.vector - want.translation.vector).norm();
            let dr = got.rotation.angle_to(&want.rotation);
            worst_pos = worst_pos.max(dp);
            worst_rot = worst_rot.max(dr);
            assert!(
                dp < 1e-5,
                "sample {n}, q = {q:?}: position differs by {dp:.2e} m"
            );
            assert!(
                dr < 1e-5,
                "sample {n}, q = {q:?}: rotation differs by {dr:.2e} rad"
            );
        }
    }
    println!("FK agreement over 100 configurations: max {worst_pos:.2e} m, {worst_rot:.2e} rad");
}

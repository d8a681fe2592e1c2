//! The built-in robot models against their published dimensions, limits sanity, and clamping.

use metaprim_core::Rng;
use metaprim_robots::{
    fk_chain, KinematicsError, Robot, RobotModel, BARRETT_WAM, BIOROB, CBI_ARM, KUKA_KR6_R900_SIXX,
};

fn close(a: [f64; 3], b: [f64; 3], tol: f64) -> bool {
    (0..3).all(|i| (a[i] - b[i]).abs() <= tol)
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

#[test]
fn wam_zero_pose_is_straight_up() {
    // Barrett: shoulder 0.346 m above the base, 0.55 + 0.30 + 0.0609 m to the flange at q = 0.
    let p = BARRETT_WAM.fk_array(&[0.0f64; 7]).unwrap();
    assert!(
        close(p.pos, [0.0, 0.0, 0.346 + 0.9109], 1e-12),
        "{:?}",
        p.pos
    );
}

#[test]
fn wam_shoulder_to_flange_distance_depends_on_elbow_only() {
    // Upper arm |(0.045, 0.55)|, forearm |(-0.045, 0.30 + 0.0609)|, elbow angle q4: the distance
    // from the shoulder to the wrist+flange along the arm follows the law of cosines, whatever
    // J1, J2, J3 do (wrist joints held at zero).
    let shoulder = [0.0, 0.0, 0.346];
    let mut rng = Rng::new(7);
    for _ in 0..50 {
        let mut q = [0.0f64; 7];
        for v in q.iter_mut().take(4) {
            *v = rng.uniform(-1.5, 1.5);
        }
        let p = BARRETT_WAM.fk_array(&q).unwrap();
        let mut q_ref = [0.0f64; 7];
        q_ref[3] = q[3];
        let p_ref = BARRETT_WAM.fk_array(&q_ref).unwrap();
        assert!((dist(p.pos, shoulder) - dist(p_ref.pos, shoulder)).abs() < 1e-12);
    }
    // Elbow at 90°: upper arm up (0.045 to the side, 0.55 up), forearm 0.3609 m along +x... the
    // distance is fixed by the two lever vectors.
    let mut q = [0.0f64; 7];
    q[3] = std::f64::consts::FRAC_PI_2;
    let d = dist(BARRETT_WAM.fk_array(&q).unwrap().pos, shoulder);
    let upper = (0.045f64.powi(2) + 0.55f64.powi(2)).sqrt();
    let fore = (0.045f64.powi(2) + 0.3609f64.powi(2)).sqrt();
    // Angle between the two links at the elbow: the arm's interior angle, from the DH geometry.
    let a1 = 0.045f64.atan2(0.55); // upper arm leans to +x by a1
    let a2 = (-0.045f64).atan2(0.3609); // forearm leans back by a2 relative to its frame
                                        // After the 90° elbow the forearm axis is rotated by 90° about the elbow.
    let u = [a1.sin() * upper, a1.cos() * upper];
    let ang = std::f64::consts::FRAC_PI_2;
    let f_local = [a2.sin() * fore, a2.cos() * fore];
    // Rotation in the x-z plane by the elbow angle (positive q4 brings the forearm forward).
    let f = [
        f_local[0] * ang.cos() + f_local[1] * ang.sin(),
        -f_local[0] * ang.sin() + f_local[1] * ang.cos(),
    ];
    let expect = ((u[0] + f[0]).powi(2) + (u[1] + f[1]).powi(2)).sqrt();
    assert!((d - expect).abs() < 1e-9, "d {d} expect {expect}");
}

#[test]
fn kuka_zero_and_home_pose() {
    // ROS-Industrial / KUKA datasheet geometry: 0.400 base, 0.025 offset, 0.455 upper arm,
    // 0.035 A3 offset, 0.420 forearm, 0.080 flange.
    let p = KUKA_KR6_R900_SIXX.fk_array(&[0.0f64; 6]).unwrap();
    assert!(close(p.pos, [0.980, 0.0, 0.435], 1e-12), "{:?}", p.pos);
    // The flange's z axis points forward along +x at q = 0 ($FLANGE convention).
    assert!(close(
        [p.rot[0][2], p.rot[1][2], p.rot[2][2]],
        [1.0, 0.0, 0.0],
        1e-12
    ));
    // KUKA home: A2 = -90°, A3 = +90°: upper arm vertical, forearm horizontal.
    let d = std::f64::consts::FRAC_PI_2;
    let p = KUKA_KR6_R900_SIXX
        .fk_array(&[0.0, -d, d, 0.0, 0.0, 0.0])
        .unwrap();
    assert!(close(p.pos, [0.525, 0.0, 0.890], 1e-12), "{:?}", p.pos);
    // A1 turns about -z: +A1 swings the arm to -y.
    let p = KUKA_KR6_R900_SIXX
        .fk_array(&[d, 0.0, 0.0, 0.0, 0.0, 0.0])
        .unwrap();
    assert!(close(p.pos, [0.0, -0.980, 0.435], 1e-12), "{:?}", p.pos);
    // Reach (A1 axis to wrist centre, arm stretched) matches the datasheet's 901.5 mm within 1 mm.
    let reach = (0.900f64.powi(2) + 0.035f64.powi(2)).sqrt();
    assert!((reach - 0.9015).abs() < 1e-3);
}

#[test]
fn cbi_and_biorob_zero_poses() {
    let p = CBI_ARM.fk_array(&[0.0f64; 7]).unwrap();
    assert!(
        close(p.pos, [0.0, 0.0, -0.386 * 1.55], 1e-12),
        "{:?}",
        p.pos
    );
    let mut q = [0.0f64; 7];
    q[0] = std::f64::consts::FRAC_PI_2; // shoulder flexion: arm forward
    let p = CBI_ARM.fk_array(&q).unwrap();
    assert!(close(p.pos, [0.386 * 1.55, 0.0, 0.0], 1e-12), "{:?}", p.pos);

    let p = BIOROB.fk_array(&[0.0f64; 4]).unwrap();
    assert!(close(p.pos, [0.0, 0.0, 1.10], 1e-12));
    let p = BIOROB
        .fk_array(&[0.0, std::f64::consts::FRAC_PI_2, 0.0, 0.0])
        .unwrap();
    assert!(close(p.pos, [0.95, 0.0, 0.15], 1e-12), "{:?}", p.pos);
}

fn limits_sane<const N: usize>(r: &RobotModel<N>) {
    for (i, j) in r.joints.iter().enumerate() {
        assert!(
            j.lower_rad.is_finite() && j.upper_rad.is_finite(),
            "{} {i}",
            r.name
        );
        assert!(j.lower_rad < j.upper_rad, "{} joint {i} range", r.name);
        assert!(j.upper_rad - j.lower_rad <= 4.0 * std::f64::consts::PI);
        assert!(
            j.velocity_rad_s > 0.0 && j.velocity_rad_s < 20.0,
            "{} joint {i}",
            r.name
        );
        assert!(r.joint_name(i).is_some_and(|n| !n.is_empty()));
    }
    let l = r.position_limits::<f64>();
    assert!(metaprim_robots::Limits::new(l.lo, l.hi).is_ok());
    let v = r.velocity_limits::<f32>();
    assert!(metaprim_robots::Limits::new(v.lo, v.hi).is_ok());
    assert_eq!(r.dof(), N);
}

#[test]
fn limits_are_sane() {
    limits_sane(&BARRETT_WAM);
    limits_sane(&KUKA_KR6_R900_SIXX);
    limits_sane(&CBI_ARM);
    limits_sane(&BIOROB);
    assert_eq!(BARRETT_WAM.dof(), 7);
    assert_eq!(KUKA_KR6_R900_SIXX.dof(), 6);
    assert!((4..=5).contains(&BIOROB.dof()));
}

#[test]
fn clamping_positions_and_velocities() {
    let mut q = [10.0f64, -10.0, f64::NAN, 0.5, 0.0, f64::INFINITY, 0.0];
    assert!(BARRETT_WAM.clamp_positions(&mut q).unwrap());
    assert_eq!(q[0], 2.6);
    assert_eq!(q[1], -2.0);
    assert_eq!(q[2], 0.0); // NaN to the middle of [-2.8, 2.8]
    assert_eq!(q[3], 0.5);
    assert_eq!(q[5], 1.6);
    let mut inside = [0.1f64; 7];
    assert!(!BARRETT_WAM.clamp_positions(&mut inside).unwrap());
    let mut qd = [100.0f32; 6];
    assert!(KUKA_KR6_R900_SIXX.clamp_velocities(&mut qd).unwrap());
    assert!((qd[5] - (615.0f32).to_radians()).abs() < 1e-4);
    let mut short = [0.0f64; 3];
    assert_eq!(
        BARRETT_WAM.clamp_positions(&mut short),
        Err(KinematicsError::WrongDof {
            expected: 7,
            got: 3
        })
    );
    // The firmware path: the Limits table clamps the same way.
    let mut arr = [10.0f32; 7];
    BARRETT_WAM.position_limits::<f32>().clamp(&mut arr);
    assert_eq!(arr[3], 3.1);
}

#[test]
fn fk_rejects_bad_input_and_agrees_across_precisions() {
    assert_eq!(
        BARRETT_WAM.fk(&[0.0f64; 6]),
        Err(KinematicsError::WrongDof {
            expected: 7,
            got: 6
        })
    );
    assert_eq!(
        BARRETT_WAM.fk(&[f64::NAN; 7]),
        Err(KinematicsError::NotFinite)
    );
    let mut bad = KUKA_KR6_R900_SIXX;
    bad.joints[2].axis = [0.0; 3];
    assert_eq!(bad.fk(&[0.0f64; 6]), Err(KinematicsError::BadAxis));

    let mut rng = Rng::new(3);
    for _ in 0..100 {
        let q64: [f64; 7] = std::array::from_fn(|_| rng.uniform(-1.5, 1.5));
        let q32 = q64.map(|v| v as f32);
        let a = BARRETT_WAM.fk_array(&q64).unwrap();
        let b = BARRETT_WAM.fk_array(&q32).unwrap();
        for i in 0..3 {
            assert!((a.pos[i] - f64::from(b.pos[i])).abs() < 1e-5);
        }
        // Rotation stays orthonormal.
        for r in 0..3 {
            let n: f64 = (0..3).map(|c| a.rot[r][c] * a.rot[r][c]).sum();
            assert!((n - 1.0).abs() < 1e-12);
        }
    }
    // Frames are reported base to tool, the last one equals the returned pose.
    let mut count = 0;
    let mut last = None;
    let p = fk_chain(&CBI_ARM.joints, &CBI_ARM.tool, &[0.2f64; 7], |i, f| {
        count += 1;
        if i == 7 {
            last = Some(*f);
        }
    })
    .unwrap();
    assert_eq!(count, 8);
    assert_eq!(last, Some(p));
}

//! Built-in robots against their URDF export, and URDF loading of user arms.

use metaprim_core::Rng;
use metaprim_robots::{Robot, RobotModel, BARRETT_WAM, BIOROB, CBI_ARM, KUKA_KR6_R900_SIXX};
use metaprim_tasks::robot_urdf::{to_urdf_string, UrdfError, UrdfRobot};

fn agree<const N: usize>(model: &RobotModel<N>, seed: u64) {
    let xml = to_urdf_string(model).unwrap();
    let loaded = UrdfRobot::from_urdf_str(&xml, None).unwrap();
    assert_eq!(loaded.name(), model.name);
    assert_eq!(loaded.dof(), N);
    for i in 0..N {
        assert_eq!(loaded.joint_name(i), model.joint_name(i));
        let (a, b) = (&loaded.joints[i], &model.joints[i]);
        assert_eq!(a.lower_rad, b.lower_rad, "{} joint {i}", model.name);
        assert_eq!(a.upper_rad, b.upper_rad);
        assert_eq!(a.velocity_rad_s, b.velocity_rad_s);
    }
    let mut rng = Rng::new(seed);
    for _ in 0..200 {
        let q: [f64; N] = std::array::from_fn(|i| {
            let j = &model.joints[i];
            rng.uniform(j.lower_rad, j.upper_rad)
        });
        let a = model.fk_array(&q).unwrap();
        let b = loaded.fk(&q).unwrap();
        for r in 0..3 {
            assert!((a.pos[r] - b.pos[r]).abs() < 1e-12, "{} pos", model.name);
            for c in 0..3 {
                assert!(
                    (a.rot[r][c] - b.rot[r][c]).abs() < 1e-12,
                    "{} rot",
                    model.name
                );
            }
        }
    }
}

#[test]
fn builtin_models_agree_with_their_urdf_export() {
    agree(&BARRETT_WAM, 1);
    agree(&KUKA_KR6_R900_SIXX, 2);
    agree(&CBI_ARM, 3);
    agree(&BIOROB, 4);
}

/// A user's arm written by hand: fixed joints before, between and after the moving ones, a
/// continuous joint, and link elements with meshes that metaprim ignores.
const USER_ARM: &str = r#"<?xml version="1.0"?>
<robot name="user_arm">
  <link name="world"/>
  <link name="base"><visual><geometry><box size="0.1 0.1 0.1"/></geometry></visual></link>
  <link name="l1"/><link name="l1b"/><link name="l2"/><link name="flange"/><link name="tcp"/>
  <joint name="mount" type="fixed"><parent link="world"/><child link="base"/>
    <origin xyz="0 0 0.5" rpy="0 0 1.5707963267948966"/></joint>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit lower="-2" upper="2" velocity="3" effort="10"/></joint>
  <joint name="spacer" type="fixed"><parent link="l1"/><child link="l1b"/>
    <origin xyz="0.3 0 0" rpy="0.3 0 0"/></joint>
  <joint name="j2" type="continuous"><parent link="l1b"/><child link="l2"/>
    <origin xyz="0.2 0 0"/><axis xyz="0 1 0"/><limit velocity="5" effort="10"/></joint>
  <joint name="f" type="fixed"><parent link="l2"/><child link="flange"/><origin xyz="0.1 0 0"/></joint>
  <joint name="t" type="fixed"><parent link="flange"/><child link="tcp"/>
    <origin xyz="0 0 0.05" rpy="0 0.5 0"/></joint>
</robot>"#;

#[test]
fn user_urdf_folds_fixed_joints_and_round_trips() {
    let arm = UrdfRobot::from_urdf_str(USER_ARM, None).unwrap();
    assert_eq!(arm.dof(), 2);
    assert_eq!(arm.joint_names, ["j1", "j2"]);
    assert_eq!(arm.tip_link, "tcp");
    // At q = 0: mount turns x to y, so the 0.3 + 0.2 + 0.1 m along x end up along +y; the tool's
    // 0.05 m along z is tilted by the spacer's roll 0.3 about the link's x axis (world +y), which
    // tips local z towards local -y, i.e. world +x.
    let p = arm.fk(&[0.0f64, 0.0]).unwrap();
    let expect = [0.05 * 0.3f64.sin(), 0.6, 0.5 + 0.1 + 0.05 * 0.3f64.cos()];
    for i in 0..3 {
        assert!(
            (p.pos[i] - expect[i]).abs() < 1e-12,
            "{:?} vs {expect:?}",
            p.pos
        );
    }
    // j1 turns the arm about the vertical axis: the distance to the axis is kept.
    let p1 = arm.fk(&[1.0f64, 0.0]).unwrap();
    let r0 = (p.pos[0].powi(2) + p.pos[1].powi(2)).sqrt();
    let r1 = (p1.pos[0].powi(2) + p1.pos[1].powi(2)).sqrt();
    assert!((r0 - r1).abs() < 1e-12);
    assert_eq!(arm.joints[1].upper_rad, 2.0 * std::f64::consts::PI);
    // Export and reload: same kinematics.
    let again = UrdfRobot::from_urdf_str(&to_urdf_string(&arm).unwrap(), None).unwrap();
    let mut rng = Rng::new(9);
    for _ in 0..50 {
        let q: [f64; 2] = [rng.uniform(-2.0, 2.0), rng.uniform(-6.0, 6.0)];
        let (a, b) = (arm.fk(&q).unwrap(), again.fk(&q).unwrap());
        for i in 0..3 {
            assert!((a.pos[i] - b.pos[i]).abs() < 1e-12);
        }
    }
    // A tip in the middle of the chain.
    let short = UrdfRobot::from_urdf_str(USER_ARM, Some("l1b")).unwrap();
    assert_eq!(short.dof(), 1);
}

#[test]
fn bad_urdfs_are_errors_not_panics() {
    assert!(matches!(
        UrdfRobot::from_urdf_str("<robot", None),
        Err(UrdfError::Parse(_))
    ));
    let prismatic = USER_ARM.replace(
        r#"name="j1" type="revolute""#,
        r#"name="j1" type="prismatic""#,
    );
    assert!(matches!(
        UrdfRobot::from_urdf_str(&prismatic, None),
        Err(UrdfError::UnsupportedJoint { .. })
    ));
    let inverted = USER_ARM.replace(r#"lower="-2" upper="2""#, r#"lower="2" upper="-2""#);
    assert!(matches!(
        UrdfRobot::from_urdf_str(&inverted, None),
        Err(UrdfError::BadValue { .. })
    ));
    let zero_axis = USER_ARM.replace(r#"<axis xyz="0 0 1"/>"#, r#"<axis xyz="0 0 0"/>"#);
    assert!(matches!(
        UrdfRobot::from_urdf_str(&zero_axis, None),
        Err(UrdfError::BadValue { .. })
    ));
    let nan = USER_ARM.replace(r#"xyz="0.2 0 0""#, r#"xyz="NaN 0 0""#);
    assert!(UrdfRobot::from_urdf_str(&nan, None).is_err());
    assert!(matches!(
        UrdfRobot::from_urdf_str(USER_ARM, Some("nope")),
        Err(UrdfError::NotAChain(_))
    ));
    let only_fixed = r#"<robot name="r"><link name="a"/><link name="b"/>
      <joint name="x" type="fixed"><parent link="a"/><child link="b"/></joint></robot>"#;
    assert!(matches!(
        UrdfRobot::from_urdf_str(only_fixed, None),
        Err(UrdfError::NoJoints)
    ));
    let two_roots = r#"<robot name="r"><link name="a"/><link name="b"/></robot>"#;
    assert!(matches!(
        UrdfRobot::from_urdf_str(two_roots, None),
        Err(UrdfError::NotAChain(_))
    ));
}

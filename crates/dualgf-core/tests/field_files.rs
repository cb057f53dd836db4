//! The shipped field files, read by the core itself, and malformed ones refused by name.

use std::path::PathBuf;
use std::sync::Arc;

use dualgf_core::networks::{FieldFile, NativeFields, NativeNetwork, NetworkError};
use dualgf_core::{DualGfConfig, FieldPair, LambdaRule, StepNorm, run_dualgf};
use dualgf_sim::VecEnv;
use dualgf_sim::balls::{BallConfig, BallEnv, BallTask};

fn shipped(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../python/dualgf/data/fields")
        .join(format!("{name}.safetensors"))
}

fn read(name: &str) -> FieldFile {
    FieldFile::read(shipped(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

#[test]
fn every_shipped_field_is_a_native_network() {
    for (name, network) in [
        ("navigation-target", "navigation-posterior-mlp"),
        ("navigation-support", "navigation-gated-mlp"),
        ("circling-target", "ball-gnn"),
        ("clustering-target", "ball-gnn"),
        ("circling-clustering-target", "ball-gnn"),
        ("balls-support", "ball-pair"),
    ] {
        let file = read(name);
        assert_eq!(file.metadata.network.name, network, "{name}");
        assert_eq!(file.metadata.t, 0.01, "{name}");
        NativeNetwork::from_file(&file).unwrap_or_else(|e| panic!("{name}: {e}"));
    }
}

#[test]
fn the_ball_pair_plans_a_clustering_episode_natively() {
    let mut fields =
        NativeFields::from_files(&read("clustering-target"), &read("balls-support")).unwrap();
    // The support field is trained on 30 balls and reads the 21 of a scene.
    assert_eq!(fields.dim(), None);
    assert!(fields.reads(63) && fields.agent_dim(63) == 42);
    let cfg = Arc::new(BallConfig::default());
    let env = BallEnv::new(cfg.clone(), BallTask::Clustering, 0).unwrap();
    let mut envs = VecEnv::new(vec![env]).unwrap();
    let config = DualGfConfig {
        v_max: cfg.v_max,
        lambda0: 1.0,
        mu_lambda: 0.01,
        c_prime: 8.0,
        lambda_grad_clip: 10.0,
        rule: LambdaRule::Adaptive,
        step_norm: StepNorm::Euclidean,
        settle: None,
    };
    let record = run_dualgf(&mut envs, &mut fields, &config, 10).unwrap();
    assert!(record.states.iter().all(|v| v.is_finite()));
    // A class out of range is an error of the state, not a panic.
    let mut state = vec![0.0f32; 63];
    state[2] = 7.0;
    let (mut t, mut s) = (vec![0.0; 42], vec![0.0; 42]);
    let err = fields
        .evaluate(&state, 1, &mut t, Some(&mut s))
        .unwrap_err();
    assert!(matches!(err, NetworkError::State(_)), "{err}");
}

#[test]
fn malformed_files_are_named_errors() {
    let bytes = std::fs::read(shipped("navigation-support")).unwrap();
    let file_error = |bytes: &[u8]| match FieldFile::parse(bytes) {
        Err(NetworkError::File(m)) => m,
        Err(other) => panic!("another error: {other}"),
        Ok(_) => panic!("a malformed file was read"),
    };
    assert!(file_error(&bytes[..100]).contains("not a dualgf field file"));
    assert!(file_error(b"garbage").contains("not a dualgf field file"));
    assert!(file_error(&[]).contains("not a dualgf field file"));
    // Metadata edited in place (same length, so the header stays valid JSON; found in the
    // bytes, as the length prefix before it need not be UTF-8).
    let edit = |from: &str, to: &str| {
        assert_eq!(from.len(), to.len());
        let at = bytes
            .windows(from.len())
            .position(|w| w == from.as_bytes())
            .unwrap_or_else(|| panic!("{from} in the header"));
        let mut edited = bytes.clone();
        edited[at..at + from.len()].copy_from_slice(to.as_bytes());
        edited
    };
    let t_error = file_error(&edit(r#"\"t\": 0.01"#, r#"\"t\": 5.00"#));
    assert!(t_error.contains("t must be"), "{t_error}");
    assert!(file_error(&edit(r#"\"dim\": 24"#, r#"\"dim\": 25"#)).contains("layout"));
    assert!(
        file_error(&edit(
            r#"\"format_version\": 2"#,
            r#"\"format_version\": 3"#
        ))
        .contains("version")
    );
    let unknown = FieldFile::parse(&edit(
        r#"\"name\": \"navigation-gated-mlp\""#,
        r#"\"name\": \"navigation-gated-xyz\""#,
    ))
    .unwrap();
    assert!(matches!(
        NativeNetwork::from_file(&unknown),
        Err(NetworkError::Unknown(name)) if name == "navigation-gated-xyz"
    ));
}

//! External models over the subprocess protocol, against the real reference server in
//! examples/: normal answers, and a server that crashes, hangs, returns the wrong length,
//! NaN or garbage — each recorded as a model error while the next request succeeds; binary
//! arrays and batches over both transports.

use std::sync::Arc;
use std::time::Duration;

use graspbed::affordance::external::ExternalModel;
use graspbed::affordance::model::{GroundTruth, Model, ModelError, ModelInput};

fn server(flags: &[&str], timeout: Duration) -> Model {
    let mut argv = vec![
        "python3".to_string(),
        concat!(env!("CARGO_MANIFEST_DIR"), "/examples/reference_server.py").to_string(),
    ];
    argv.extend(flags.iter().map(|s| s.to_string()));
    Model::Blind(Arc::new(
        ExternalModel::start(argv, timeout).expect("the reference server starts"),
    ))
}

const POINTS: [[f32; 3]; 4] = [
    [0.0, 0.0, -0.5],
    [0.5, 0.0, 0.0],
    [0.0, 0.0, 0.5],
    [-0.1, 0.1, 0.0],
];

const NORMALS: [[f32; 3]; 4] = [
    [0.0, 0.0, -1.0],
    [1.0, 0.0, 0.0],
    [0.0, 0.0, 1.0],
    [-0.6, 0.8, 0.0],
];

const ROWS: [[f32; 18]; 4] = [[0.0; 18]; 4];

fn ask(model: &Model, instruction: &str) -> Result<Vec<f32>, ModelError> {
    model.predict(
        &ModelInput {
            points: &POINTS,
            normals: Some(&NORMALS),
            instruction,
            label: None,
        },
        &GroundTruth {
            labels: &ROWS,
            free: None,
        },
    )
}

/// One batch through [`Model::predict_batch`]: each instruction on all the points, except
/// that `half:` in front of it sends only the first two.
fn ask_batch(model: &Model, instructions: &[&str]) -> Vec<Result<Vec<f32>, ModelError>> {
    let inputs: Vec<ModelInput> = instructions
        .iter()
        .map(|i| match i.strip_prefix("half:") {
            Some(rest) => ModelInput {
                points: &POINTS[..2],
                normals: Some(&NORMALS[..2]),
                instruction: rest,
                label: None,
            },
            None => ModelInput {
                points: &POINTS,
                normals: Some(&NORMALS),
                instruction: i,
                label: None,
            },
        })
        .collect();
    let truths: Vec<GroundTruth> = inputs
        .iter()
        .map(|i| GroundTruth {
            labels: &ROWS[..i.points.len()],
            free: None,
        })
        .collect();
    model.predict_batch(&inputs, &truths)
}

/// Scores equal up to the f32 rounding the JSON text form adds (graspbed writes the shortest
/// decimal of each f32, Python reads it as f64).
fn same_scores(a: &[f32], b: &[f32]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-6)
}

fn failed_with(r: &Result<Vec<f32>, ModelError>, says: &str) -> bool {
    matches!(r, Err(ModelError::Failed(m)) if m.contains(says))
}

/// Checks a reference server started with `--binary --batch --fail-on Refuse` against one
/// started with no flags: same scores, one batch request, a refusal failing only its cloud,
/// and malformed base64 from `bad` (`--binary --bad-base64`) named as such.
fn check_binary_batches(fast: &Model, plain: &Model, bad: &Model) {
    let want = [
        ask(plain, "Open the bottle").unwrap(),
        ask(plain, "Hold it").unwrap(),
    ];
    assert!(same_scores(
        &ask(fast, "Open the bottle").unwrap(),
        &want[0]
    ));
    let batch = ask_batch(
        fast,
        &["Open the bottle", "Refuse it", "Hold it", "half:Hold it"],
    );
    assert!(same_scores(batch[0].as_ref().unwrap(), &want[0]));
    assert!(
        failed_with(&batch[1], "refusing `Refuse it`"),
        "{:?}",
        batch[1]
    );
    assert!(same_scores(batch[2].as_ref().unwrap(), &want[1]));
    assert_eq!(batch[3].as_ref().unwrap().len(), 2);
    assert!(failed_with(
        &ask(bad, "Hold it"),
        "`scores_b64` is not base64"
    ));
    let batch = ask_batch(bad, &["Hold it", "Open it"]);
    assert!(
        batch.iter().all(|r| failed_with(r, "not base64")),
        "{batch:?}"
    );
}

#[test]
fn the_reference_server_answers_and_names_itself() {
    let m = server(&[], Duration::from_secs(20));
    assert_eq!(m.metadata().name, "reference");
    let open = ask(&m, "Open the bottle").unwrap();
    assert_eq!(open.len(), 4);
    assert_eq!(open[2], 1.0, "the top point scores highest for `open`");
    let hold = ask(&m, "Hold the mug").unwrap();
    assert!(
        hold[1] > hold[0],
        "the protruding point scores higher for `hold`"
    );
    let spec = Model::from_spec(&format!(
        "external:python3 {}/examples/reference_server.py",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap();
    assert_eq!(ask(&spec, "Open the bottle").unwrap(), open);
}

#[test]
fn misbehaving_servers_are_recorded_and_replaced() {
    // Crashes after one answer: the second request fails, the third gets a fresh server.
    let crash = server(&["--crash-after", "1"], Duration::from_secs(20));
    assert!(ask(&crash, "Hold it").is_ok());
    assert!(
        matches!(ask(&crash, "Hold it"), Err(ModelError::Failed(m)) if m.contains("closed its output"))
    );
    assert!(ask(&crash, "Hold it").is_ok());
    // Hangs on its second request: a timeout, then a fresh server.
    let hang = server(&["--hang-on", "2"], Duration::from_secs(2));
    assert!(ask(&hang, "Hold it").is_ok());
    assert!(matches!(ask(&hang, "Hold it"), Err(ModelError::Failed(m)) if m.contains("within")));
    assert!(ask(&hang, "Hold it").is_ok());
    // Wrong length, NaN and garbage: each a model error naming the cause.
    let short = server(&["--wrong-length"], Duration::from_secs(20));
    assert_eq!(
        ask(&short, "Hold it"),
        Err(ModelError::WrongLength {
            expected: 4,
            got: 3
        })
    );
    let nan = server(&["--nan"], Duration::from_secs(20));
    assert!(
        matches!(ask(&nan, "Hold it"), Err(ModelError::Failed(m)) if m.contains("bad JSON"))
            || matches!(ask(&nan, "Hold it"), Err(ModelError::NonFinite { .. }))
    );
    let garbage = server(&["--garbage"], Duration::from_secs(20));
    assert!(
        matches!(ask(&garbage, "Hold it"), Err(ModelError::Failed(m)) if m.contains("bad JSON"))
    );
    // A program that does not exist is a clear error, not a panic.
    assert!(ExternalModel::start(vec!["/no/such/program".into()], Duration::from_secs(1)).is_err());
}

#[test]
fn binary_arrays_and_batches_over_stdio() {
    let t = Duration::from_secs(20);
    check_binary_batches(
        &server(&["--binary", "--batch", "--fail-on", "Refuse"], t),
        &server(&[], t),
        &server(&["--binary", "--bad-base64"], t),
    );
    // Binary answers are validated like JSON ones.
    assert_eq!(
        ask(&server(&["--binary", "--wrong-length"], t), "Hold it"),
        Err(ModelError::WrongLength {
            expected: 4,
            got: 3
        })
    );
    // A batch server that crashes after its first request: three clouds in one request
    // succeed, the next batch fails whole with the cause, and the one after gets a fresh
    // server.
    let crash = server(&["--batch", "--crash-after", "1"], t);
    assert!(ask_batch(&crash, &["Hold it"; 3]).iter().all(Result::is_ok));
    let failed = ask_batch(&crash, &["Hold it"; 3]);
    assert!(
        failed
            .iter()
            .all(|r| failed_with(r, "closed its output") || failed_with(r, "writing the request")),
        "{failed:?}"
    );
    assert!(ask_batch(&crash, &["Hold it"; 2]).iter().all(Result::is_ok));
    // Without `batch` in the handshake, clouds go one request each: this server's crash after
    // two requests fails only the third cloud.
    let single = server(&["--crash-after", "2"], t);
    let r = ask_batch(&single, &["Hold it"; 3]);
    assert!(r[0].is_ok() && r[1].is_ok() && r[2].is_err(), "{r:?}");
}

#[test]
fn argv_lists_are_split_without_a_shell() {
    assert_eq!(
        ExternalModel::parse_argv(r#"python3 serve.py --name "my model" -v"#),
        ["python3", "serve.py", "--name", "my model", "-v"]
    );
    assert!(ExternalModel::parse_argv("   ").is_empty());
}

mod http {
    use std::io::{Read, Write};
    use std::net::TcpListener;
    use std::process::{Child, Command};
    use std::sync::Arc;
    use std::time::Duration;

    use graspbed::affordance::http::HttpModel;
    use graspbed::affordance::model::{Model, ModelError};

    use super::{POINTS, ask, ask_batch, check_binary_batches, failed_with};

    struct Server(Child);
    impl Drop for Server {
        fn drop(&mut self) {
            let _ = self.0.kill();
            let _ = self.0.wait();
        }
    }

    fn free_port() -> u16 {
        TcpListener::bind("127.0.0.1:0")
            .unwrap()
            .local_addr()
            .unwrap()
            .port()
    }

    fn reference(flags: &[&str]) -> (Server, String) {
        let port = free_port();
        let child = Command::new("python3")
            .arg(concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/examples/reference_server.py"
            ))
            .args(["--http", &port.to_string()])
            .args(flags)
            .spawn()
            .unwrap();
        (Server(child), format!("http://127.0.0.1:{port}/predict"))
    }

    #[test]
    fn the_reference_server_answers_over_http_as_over_stdio() {
        let (_server, url) = reference(&[]);
        let model = connect(&url);
        assert_eq!(model.metadata().name, "reference");
        let stdio = super::server(&[], Duration::from_secs(20));
        assert_eq!(
            ask(&model, "Open the bottle").unwrap(),
            ask(&stdio, "Open the bottle").unwrap()
        );
        assert_eq!(ask(&model, "Hold it").unwrap().len(), POINTS.len());
    }

    fn connect(url: &str) -> Model {
        Model::Blind(Arc::new(
            HttpModel::connect(url, Duration::from_secs(10), 8).expect("the HTTP server comes up"),
        ))
    }

    #[test]
    fn binary_arrays_and_batches_over_http() {
        let (_fast, fast) = reference(&["--binary", "--batch", "--fail-on", "Refuse"]);
        let (_plain, plain) = reference(&[]);
        let (_bad, bad) = reference(&["--binary", "--bad-base64"]);
        check_binary_batches(&connect(&fast), &connect(&plain), &connect(&bad));
        // A batch server that exits after one request: three clouds in one POST succeed, then
        // the whole next batch fails with the cause.
        let (_crash, url) = reference(&["--batch", "--crash-after", "1"]);
        connect(&url); // waits until the server is up; a GET is not counted
        let once = Model::Blind(Arc::new(
            HttpModel::connect(&url, Duration::from_secs(10), 0).unwrap(),
        ));
        assert!(ask_batch(&once, &["Hold it"; 3]).iter().all(Result::is_ok));
        let failed = ask_batch(&once, &["Hold it"; 3]);
        assert!(
            failed.iter().all(|r| failed_with(r, "1 attempts")),
            "{failed:?}"
        );
    }

    #[test]
    fn http_failures_are_model_errors_with_their_cause() {
        let (_server, url) = reference(&["--garbage"]);
        let model = connect(&url);
        assert!(
            matches!(ask(&model, "Hold it"), Err(ModelError::Failed(m)) if m.contains("bad JSON"))
        );
        let (_short, url) = reference(&["--wrong-length"]);
        let model = connect(&url);
        assert_eq!(
            ask(&model, "Hold it"),
            Err(ModelError::WrongLength {
                expected: 4,
                got: 3
            })
        );
        // Nobody listening: connection refused, retried, then a clear error.
        let refused = HttpModel::connect(
            &format!("http://127.0.0.1:{}/", free_port()),
            Duration::from_secs(1),
            1,
        );
        assert!(matches!(refused, Err(ModelError::Failed(m)) if m.contains("2 attempts")));
        // A server that answers 500.
        let listener = TcpListener::bind("127.0.0.1:0").unwrap();
        let port = listener.local_addr().unwrap().port();
        std::thread::spawn(move || {
            for stream in listener.incoming().take(1) {
                let mut s = stream.unwrap();
                let mut buf = [0u8; 1024];
                let _ = s.read(&mut buf);
                let _ = s.write_all(b"HTTP/1.1 500 Internal Server Error\r\nContent-Length: 4\r\nConnection: close\r\n\r\noops");
            }
        });
        let failing = HttpModel::connect(
            &format!("http://127.0.0.1:{port}/"),
            Duration::from_secs(2),
            0,
        );
        assert!(matches!(failing, Err(ModelError::Failed(m)) if m.contains("HTTP 500")));
    }
}

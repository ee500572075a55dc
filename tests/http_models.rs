//! HTTP models as people serve them: graspbed's client against a real FastAPI + uvicorn
//! server on loopback (tests/python/fastapi_server.py, with examples/reference_server.py's
//! model behind it), started here as a subprocess: plain and chunked (streamed) answers,
//! binary batches, a bearer token (and the 401 without it, from the library and from the
//! command line's GRASPBED_MODEL_TOKEN), and, built with `--features https`, TLS with a
//! certificate from a private CA the server makes, trusted through GRASPBED_CA_FILE and
//! refused without it. Without the feature, `https://` is an error naming it.
//!
//! Python needs fastapi, uvicorn and trustme (scripts/test.sh installs them): without them
//! these tests fail saying so, they do not skip.

mod common;

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, OnceLock};
use std::time::Duration;

use graspbed::affordance::external::ExternalModel;
use graspbed::affordance::http::{HttpModel, HttpOptions};
use graspbed::affordance::model::{GroundTruth, Model, ModelError, ModelInput};

use common::{TempDir, repo, temp_dir};

const PACKAGES: &str = "fastapi uvicorn trustme";

/// Fails (never skips) when python3 lacks the server's packages, saying what to install.
fn require_packages() {
    static CHECKED: OnceLock<Result<(), String>> = OnceLock::new();
    let checked = CHECKED.get_or_init(|| {
        let o = Command::new("python3")
            .args(["-c", "import numpy, fastapi, uvicorn, trustme"])
            .output()
            .map_err(|e| format!("python3 does not run: {e}"))?;
        if o.status.success() {
            Ok(())
        } else {
            Err(String::from_utf8_lossy(&o.stderr).trim().to_string())
        }
    });
    if let Err(e) = checked {
        panic!(
            "these tests serve a model with FastAPI: install the Python packages numpy {PACKAGES} \
             (`pip install numpy {PACKAGES}`; scripts/test.sh puts them into target/test-venv) \
             — python3 said: {e}"
        );
    }
}

/// A FastAPI + uvicorn server process, killed when dropped.
struct FastApi {
    child: Child,
    port: u16,
    scheme: &'static str,
    /// Holds ca.pem (with `--tls`) and the server's stderr, for as long as the server runs.
    #[cfg_attr(not(feature = "https"), allow(dead_code))]
    dir: TempDir,
}

impl Drop for FastApi {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl FastApi {
    /// Starts tests/python/fastapi_server.py with `flags` and waits for its port.
    fn start(flags: &[&str]) -> FastApi {
        require_packages();
        let dir = temp_dir("fastapi");
        let stderr = std::fs::File::create(dir.join("stderr.txt")).unwrap();
        let tls = flags.contains(&"--tls");
        let mut command = Command::new("python3");
        command.arg(repo("tests/python/fastapi_server.py"));
        for flag in flags {
            command.arg(flag);
            if *flag == "--tls" {
                command.arg(&*dir);
            }
        }
        let mut child = command
            .stdout(Stdio::piped())
            .stderr(stderr)
            .spawn()
            .expect("python3 runs");
        // The first line is the port, printed once the socket listens; read on a thread so
        // that a server stuck before it fails the test instead of hanging it.
        let stdout = child.stdout.take().unwrap();
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let mut line = String::new();
            let _ = BufReader::new(stdout).read_line(&mut line);
            let _ = tx.send(line);
        });
        let line = rx
            .recv_timeout(Duration::from_secs(120))
            .unwrap_or_default();
        let Ok(port) = line.trim().parse() else {
            let _ = child.kill();
            let _ = child.wait();
            panic!(
                "fastapi_server.py {flags:?} did not start: {}",
                std::fs::read_to_string(dir.join("stderr.txt")).unwrap_or_default()
            );
        };
        FastApi {
            child,
            port,
            scheme: if tls { "https" } else { "http" },
            dir,
        }
    }

    fn url(&self) -> String {
        format!("{}://127.0.0.1:{}/predict", self.scheme, self.port)
    }

    /// The private CA's certificate (servers started with `--tls`).
    #[cfg(feature = "https")]
    fn ca(&self) -> std::path::PathBuf {
        self.dir.join("ca.pem")
    }
}

fn options(token: Option<&str>, ca_file: Option<&Path>) -> HttpOptions {
    HttpOptions {
        timeout: Duration::from_secs(20),
        retries: 0,
        token: token.map(str::to_string),
        ca_file: ca_file.map(Path::to_path_buf),
    }
}

fn connect(url: &str, options: &HttpOptions) -> Result<Model, ModelError> {
    HttpModel::connect_with(url, options).map(|m| Model::Blind(Arc::new(m)))
}

fn error_of<T>(r: Result<T, ModelError>) -> String {
    match r {
        Ok(_) => panic!("expected an error"),
        Err(ModelError::Failed(m)) => m,
        Err(e) => panic!("expected a failure, got {e:?}"),
    }
}

/// The reference model over its subprocess transport: the answers to compare with.
fn stdio_reference(flags: &[&str]) -> Model {
    let mut argv = vec![
        "python3".to_string(),
        repo("examples/reference_server.py")
            .to_string_lossy()
            .into_owned(),
    ];
    argv.extend(flags.iter().map(|f| f.to_string()));
    Model::Blind(Arc::new(
        ExternalModel::start(argv, Duration::from_secs(60)).expect("the reference server starts"),
    ))
}

/// 2048 points on a spiral (a mug-sized cloud): an answer of some 40 kB, hundreds of chunks.
fn cloud() -> Vec<[f32; 3]> {
    (0..2048)
        .map(|i| {
            let t = i as f32 / 2048.0;
            let a = t * 40.0;
            [0.05 * a.cos(), 0.05 * a.sin(), 0.1 * t - 0.05]
        })
        .collect()
}

fn ask(model: &Model, points: &[[f32; 3]], instruction: &str) -> Result<Vec<f32>, ModelError> {
    let labels = vec![[0.0; 18]; points.len()];
    model.predict(
        &ModelInput {
            points,
            normals: None,
            instruction,
            label: None,
        },
        &GroundTruth {
            labels: &labels,
            free: None,
        },
    )
}

/// Scores equal up to the f32 rounding of the JSON text form.
fn same_scores(a: &[f32], b: &[f32]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-6)
}

/// The response head of a plain GET on the server, lower-cased: what the server really sent,
/// read off the socket (graspbed's client hides whether the body was chunked).
fn raw_head(server: &FastApi) -> String {
    let mut s = TcpStream::connect(("127.0.0.1", server.port)).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(20))).unwrap();
    s.write_all(b"GET /predict HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n")
        .unwrap();
    let mut raw = String::new();
    let _ = s.read_to_string(&mut raw);
    raw.split("\r\n\r\n").next().unwrap().to_lowercase()
}

#[test]
fn fastapi_answers_plain_and_chunked_like_the_reference() {
    let plain = FastApi::start(&[]);
    let chunked = FastApi::start(&["--chunked"]);
    assert!(raw_head(&chunked).contains("transfer-encoding: chunked"));
    assert!(!raw_head(&plain).contains("transfer-encoding"));
    assert!(raw_head(&plain).contains("content-length"));

    let stdio = stdio_reference(&[]);
    let points = cloud();
    for server in [&plain, &chunked] {
        let model = connect(&server.url(), &options(None, None)).unwrap();
        assert_eq!(model.metadata().name, "reference");
        for instruction in ["Open the bottle", "Hold the mug"] {
            let want = ask(&stdio, &points, instruction).unwrap();
            let got = ask(&model, &points, instruction).unwrap();
            assert!(
                same_scores(&got, &want),
                "{instruction} from {}",
                server.url()
            );
        }
    }

    // Binary arrays and batches, streamed: a refusal fails its own cloud only.
    let fast = FastApi::start(&["--chunked", "--binary", "--batch", "--fail-on", "Refuse"]);
    let model = connect(&fast.url(), &options(None, None)).unwrap();
    let instructions = ["Open the bottle", "Refuse it", "Hold the mug"];
    let labels = vec![[0.0; 18]; points.len()];
    let inputs: Vec<ModelInput> = instructions
        .iter()
        .map(|instruction| ModelInput {
            points: &points,
            normals: None,
            instruction,
            label: None,
        })
        .collect();
    let truths = vec![
        GroundTruth {
            labels: &labels,
            free: None
        };
        inputs.len()
    ];
    let batch = model.predict_batch(&inputs, &truths);
    assert!(same_scores(
        batch[0].as_ref().unwrap(),
        &ask(&stdio, &points, instructions[0]).unwrap()
    ));
    assert!(
        matches!(&batch[1], Err(ModelError::Failed(m)) if m.contains("refusing `Refuse it`")),
        "{:?}",
        batch[1]
    );
    assert!(same_scores(
        batch[2].as_ref().unwrap(),
        &ask(&stdio, &points, instructions[2]).unwrap()
    ));
}

/// `graspbed eval-affordance --model URL` on a folder that holds no dataset, with only the
/// given HTTP variables in the environment: the model is connected before the data is read,
/// so stderr says either why the model failed or that the folder is empty.
fn eval_affordance_stderr(url: &str, vars: &[(&str, &str)]) -> String {
    let empty = temp_dir("http-eval");
    let mut command = Command::new(env!("CARGO_BIN_EXE_graspbed"));
    command
        .args(["eval-affordance", "--model", url, "--data"])
        .arg(&*empty)
        .env_remove("GRASPBED_MODEL_TOKEN")
        .env_remove("GRASPBED_CA_FILE")
        .env_remove("NO_PROXY")
        .env_remove("no_proxy")
        .envs(vars.iter().copied());
    let o = command.output().expect("the graspbed binary runs");
    assert!(!o.status.success());
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The model connected and the command went on to the data.
fn reached_the_data(stderr: &str) -> bool {
    stderr.contains("no samples") && !stderr.contains("the model failed")
}

#[test]
fn a_bearer_token_is_sent_and_a_missing_one_is_a_401_error() {
    const TOKEN: &str = "s3cret-token-42";
    let server = FastApi::start(&["--token", TOKEN]);
    let model = connect(&server.url(), &options(Some(TOKEN), None)).unwrap();
    assert_eq!(ask(&model, &cloud(), "Hold the mug").unwrap().len(), 2048);

    let missing = error_of(connect(&server.url(), &options(None, None)));
    assert!(
        missing.contains("HTTP 401") && missing.contains("missing or wrong bearer token"),
        "{missing}"
    );
    let wrong = error_of(connect(
        &server.url(),
        &options(Some("not-the-token"), None),
    ));
    assert!(wrong.contains("HTTP 401"), "{wrong}");
    assert!(
        !wrong.contains("not-the-token"),
        "the token leaked: {wrong}"
    );

    // The command line takes the token from GRASPBED_MODEL_TOKEN.
    let url = server.url();
    let err = eval_affordance_stderr(&url, &[("GRASPBED_MODEL_TOKEN", TOKEN)]);
    assert!(reached_the_data(&err), "{err}");
    // A proxy (here one where nobody listens) is not asked for a model on loopback.
    let proxy = ("HTTP_PROXY", "http://127.0.0.1:1");
    let err = eval_affordance_stderr(&url, &[("GRASPBED_MODEL_TOKEN", TOKEN), proxy]);
    assert!(reached_the_data(&err), "{err}");
    let err = eval_affordance_stderr(&url, &[]);
    assert!(err.contains("HTTP 401"), "{err}");
    let err = eval_affordance_stderr(&url, &[("GRASPBED_MODEL_TOKEN", "wrong-one-7")]);
    assert!(
        err.contains("HTTP 401") && !err.contains("wrong-one-7"),
        "{err}"
    );
}

#[cfg(not(feature = "https"))]
#[test]
fn https_urls_need_the_https_feature() {
    use graspbed::affordance::model::SpecError;
    let url = "https://127.0.0.1:9/predict";
    let e = error_of(connect(url, &options(None, None)));
    assert!(e.contains("`https` cargo feature"), "{e}");
    // The SPEC parser takes https:// as an HTTP model, whose start fails saying the same.
    assert!(
        matches!(Model::from_spec(url), Err(SpecError::Start(s, m)) if s == url && m.contains("`https` cargo feature"))
    );
    let e = error_of(connect("ftp://127.0.0.1/x", &options(None, None)));
    assert!(e.contains("http://HOST:PORT/PATH or https://"), "{e}");
}

#[cfg(feature = "https")]
#[test]
fn https_with_a_private_ca_given_by_graspbed_ca_file() {
    const TOKEN: &str = "tls-token-9";
    let server = FastApi::start(&["--tls", "--chunked", "--token", TOKEN]);
    let ca = server.ca();
    let url = server.url();
    let model = connect(&url, &options(Some(TOKEN), Some(&ca))).unwrap();
    assert_eq!(model.metadata().name, "reference");
    let points = cloud();
    let want = ask(&stdio_reference(&[]), &points, "Open the bottle").unwrap();
    assert!(same_scores(
        &ask(&model, &points, "Open the bottle").unwrap(),
        &want
    ));

    // Without the CA the certificate is refused at once (no retries: it will not change),
    // and the message says how to trust a private CA.
    let mut untrusting = options(Some(TOKEN), None);
    untrusting.retries = 3;
    let e = error_of(connect(&url, &untrusting));
    assert!(
        e.contains("certificate") && e.contains("GRASPBED_CA_FILE") && !e.contains("attempts"),
        "{e}"
    );
    assert!(!e.contains(TOKEN), "the token leaked: {e}");

    // CA files that cannot be used are errors naming the file.
    let dir = temp_dir("bad-ca");
    let absent = dir.join("absent.pem");
    let e = error_of(connect(&url, &options(None, Some(&absent))));
    assert!(
        e.contains("GRASPBED_CA_FILE") && e.contains(&*absent.to_string_lossy()),
        "{e}"
    );
    let text = dir.join("notes.pem");
    std::fs::write(&text, "this is no certificate\n").unwrap();
    let e = error_of(connect(&url, &options(None, Some(&text))));
    assert!(
        e.contains(&*text.to_string_lossy()) && e.contains("no certificate"),
        "{e}"
    );
    let broken = dir.join("broken.pem");
    std::fs::write(
        &broken,
        "-----BEGIN CERTIFICATE-----\nAAAA\n-----END CERTIFICATE-----\n",
    )
    .unwrap();
    let e = error_of(connect(&url, &options(None, Some(&broken))));
    assert!(
        e.contains(&*broken.to_string_lossy()) && e.contains("not usable"),
        "{e}"
    );

    // The command line takes the CA file and the token from the environment.
    let ca_s = ca.to_string_lossy().into_owned();
    let token = ("GRASPBED_MODEL_TOKEN", TOKEN);
    let err = eval_affordance_stderr(&url, &[("GRASPBED_CA_FILE", &ca_s), token]);
    assert!(reached_the_data(&err), "{err}");
    let err = eval_affordance_stderr(&url, &[token]);
    assert!(err.contains("certificate"), "{err}");
    let err = eval_affordance_stderr(&url, &[("GRASPBED_CA_FILE", &ca_s)]);
    assert!(err.contains("HTTP 401"), "{err}");
    let absent_s = absent.to_string_lossy().into_owned();
    let err = eval_affordance_stderr(&url, &[("GRASPBED_CA_FILE", &absent_s), token]);
    assert!(err.contains(&absent_s), "{err}");
}

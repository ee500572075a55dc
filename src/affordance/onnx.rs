//! ONNX models (`onnx:PATH`), run in-process by tract, a pure-Rust inference engine.
//!
//! The graph's contract (docs/model-protocol.md):
//!
//! | name     | type | shape      | meaning                                                  |
//! |----------|------|------------|----------------------------------------------------------|
//! | `points` | f32  | `[B, N, 3]` | input: the normalised cloud                             |
//! | `label`  | f32  | `[B, 18]`   | input: one-hot of the label the instruction resolves to |
//! | `scores` | f32  | `[B, N]`    | output: one score in [0, 1] per point                   |
//!
//! The label channels are in [`Affordance::channel`] order, and instructions are resolved to
//! labels by [`Resolver`], as the oracle does. B and N may be dynamic (symbols) or fixed in
//! the graph; a fixed N only accepts clouds of that size, a fixed B is filled by repeating the
//! last cloud of a batch.
//!
//! The graph is typed once with symbolic B and N (that catches a graph that cannot take the
//! contract's inputs at load time), then optimised for each concrete (B, N) it meets and
//! cached. A concrete plan is much faster than the symbolic one, and an evaluation meets very
//! few shapes: on the test model (tests/fixtures/models/tiny_affordance.onnx, 2 cores, tract
//! at opt-level 3) one 2048-point cloud runs in 0.15-0.22 ms concrete against 1.0-1.4 ms
//! symbolic, 8 such clouds in 4.0 ms against 7.2 ms, and making a plan costs about 0.6 ms.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use anyhow::{Context, bail};
use sha2::{Digest, Sha256};
use tract_onnx::pb;
use tract_onnx::prelude::*;
use tract_onnx::tract_hir::infer::Factoid;
use tract_onnx::tract_hir::internal::DimLike;

use super::instruction::Resolver;
use super::model::{AffordanceModel, MAX_BATCH, ModelError, ModelInput, ModelMetadata};
use crate::asset::label::Affordance;

/// The name of the graph's cloud input, `f32 [B, N, 3]`.
pub const POINTS_INPUT: &str = "points";
/// The name of the graph's label input, `f32 [B, 18]`.
pub const LABEL_INPUT: &str = "label";
/// The name of the graph's output, `f32 [B, N]`.
pub const SCORES_OUTPUT: &str = "scores";

/// How many label channels the `label` input has.
const LABELS: usize = Affordance::ALL.len();

/// Plans kept for distinct (B, N) shapes; past that the cache is cleared, so a caller feeding
/// ever-new shapes costs re-optimisation, never unbounded memory.
const MAX_PLANS: usize = 16;

type Plan = TypedRunnableModel<TypedModel>;

/// The batch or the cloud axis of the graph's inputs.
#[derive(Clone, Debug)]
struct Axis {
    /// The size the graph declares, if it fixes one: inputs must fit it.
    fixed: Option<usize>,
    /// What the graph is typed with: a symbol, or the fixed size.
    typed: TDim,
}

/// An ONNX affordance model, loaded and checked against the contract.
pub struct OnnxModel {
    path: PathBuf,
    metadata: ModelMetadata,
    resolver: Resolver,
    graph: Graph,
    plans: Mutex<HashMap<(usize, usize), Arc<Plan>>>,
}

impl OnnxModel {
    /// Loads the ONNX file at `path`, checks its inputs and output against the contract and
    /// types it. The errors name the path and what was expected.
    pub fn load(path: impl AsRef<Path>) -> Result<OnnxModel, ModelError> {
        let path = path.as_ref();
        let fail = |what: String| ModelError::Failed(format!("{}: {what}", path.display()));
        let bytes = std::fs::read(path).map_err(|e| fail(format!("cannot read the file: {e}")))?;
        let digest = Sha256::digest(&bytes);
        let version: String = digest[..6].iter().map(|b| format!("{b:02x}")).collect();
        let proto = tract_onnx::onnx()
            .proto_model_for_read(&mut &bytes[..])
            .map_err(|e| {
                fail(format!(
                    "not an ONNX model (the protobuf does not decode: {e})"
                ))
            })?;
        check_contract(&proto).map_err(fail)?;
        let name = proto
            .doc_string
            .lines()
            .map(str::trim)
            .find(|l| !l.is_empty())
            .map(str::to_string)
            .unwrap_or_else(|| {
                path.file_stem()
                    .map_or("onnx".into(), |s| s.to_string_lossy().into_owned())
            });
        let dir = path.parent().and_then(Path::to_str);
        // tract is given a graph already checked above, but a model file is untrusted input:
        // a panic deep inside the engine must come out as this model's error, not abort a run.
        let graph = guard(|| build(&proto, dir)).map_err(fail)?;
        Ok(OnnxModel {
            path: path.to_path_buf(),
            metadata: ModelMetadata { name, version },
            resolver: Resolver::configured(),
            graph,
            plans: Mutex::new(HashMap::new()),
        })
    }

    /// The plan for a concrete batch size and cloud size, optimised once and cached.
    fn plan(&self, b: usize, n: usize) -> Result<Arc<Plan>, ModelError> {
        let mut plans = self.plans.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(plan) = plans.get(&(b, n)) {
            return Ok(plan.clone());
        }
        let mut values = SymbolValues::default();
        for (axis, value) in [(&self.graph.batch, b), (&self.graph.points, n)] {
            if let TDim::Sym(s) = &axis.typed {
                values.set(s, value as i64);
            }
        }
        let plan = guard(|| {
            let concrete = self.graph.typed.concretize_dims(&values)?;
            Ok(Arc::new(concrete.into_optimized()?.into_runnable()?))
        })
        .map_err(|e| {
            ModelError::Failed(format!(
                "{}: cannot prepare the graph for {b} clouds of {n} points: {e}",
                self.path.display()
            ))
        })?;
        if plans.len() >= MAX_PLANS {
            plans.clear();
        }
        plans.insert((b, n), plan.clone());
        Ok(plan)
    }

    /// The one-hot label row of an instruction.
    fn label_row(&self, instruction: &str) -> Result<[f32; LABELS], ModelError> {
        let label = self.resolver.resolve(instruction).label.ok_or_else(|| {
            ModelError::Failed(format!(
                "`{instruction}` resolves to no affordance label, and the ONNX model needs one"
            ))
        })?;
        let mut row = [0.0; LABELS];
        row[label.channel()] = 1.0;
        Ok(row)
    }

    /// Checks one input against the graph's fixed cloud size, if it has one.
    fn check_size(&self, n: usize) -> Result<(), ModelError> {
        match self.graph.points.fixed {
            Some(fixed) if fixed != n => Err(ModelError::Failed(format!(
                "{}: the graph takes clouds of exactly {fixed} points, this one has {n}",
                self.path.display()
            ))),
            _ => Ok(()),
        }
    }

    /// Runs the graph once on clouds of equal size, with their label rows. `clouds` is not
    /// empty and no longer than the graph's batch size, if fixed.
    fn run(
        &self,
        clouds: &[&[[f32; 3]]],
        labels: &[[f32; LABELS]],
    ) -> Result<Vec<Vec<f32>>, ModelError> {
        let n = clouds[0].len();
        let used = clouds.len();
        // A graph with a fixed batch size gets its batch filled up with the last cloud; those
        // rows' scores are dropped.
        let b = self.graph.batch.fixed.unwrap_or(used);
        let fill = |i: usize| i.min(used - 1);
        let points: Vec<f32> = (0..b)
            .flat_map(|i| clouds[fill(i)].iter().flatten().copied())
            .collect();
        let label: Vec<f32> = (0..b).flat_map(|i| labels[fill(i)]).collect();
        let failed = |e: String| {
            ModelError::Failed(format!(
                "{}: inference on {b} clouds of {n} points: {e}",
                self.path.display()
            ))
        };
        let plan = self.plan(b, n)?;
        let outputs = guard(|| {
            let points = Tensor::from_shape(&[b, n, 3], &points)?;
            let label = Tensor::from_shape(&[b, LABELS], &label)?;
            let inputs = if self.graph.points_slot < self.graph.label_slot {
                tvec!(points.into_tvalue(), label.into_tvalue())
            } else {
                tvec!(label.into_tvalue(), points.into_tvalue())
            };
            plan.run(inputs)
        })
        .map_err(failed)?;
        let scores = outputs[0]
            .to_array_view::<f32>()
            .map_err(|e| failed(format!("the output is not f32: {e}")))?;
        if scores.shape() != [b, n] {
            return Err(failed(format!(
                "`{SCORES_OUTPUT}` has shape {:?}, expected [{b}, {n}]",
                scores.shape()
            )));
        }
        Ok(scores
            .outer_iter()
            .take(used)
            .map(|row| row.iter().copied().collect())
            .collect())
    }
}

/// Runs `f`, turning both its errors and a panic inside tract into a message.
fn guard<T>(f: impl FnOnce() -> TractResult<T>) -> Result<T, String> {
    match crate::panic::catch(f) {
        Ok(Ok(v)) => Ok(v),
        Ok(Err(e)) => Err(format!("{e:#}")),
        Err(message) => Err(format!("the ONNX engine panicked: {message}")),
    }
}

/// What [`build`] makes of a checked graph.
struct Graph {
    /// Typed (B and N as symbols where the graph allows it) and decluttered: the source of
    /// every plan.
    typed: TypedModel,
    batch: Axis,
    points: Axis,
    /// Where `points` and `label` go in the graph's input list.
    points_slot: usize,
    label_slot: usize,
}

/// Checks the graph's declared inputs and outputs against the contract before tract sees them
/// (tract expects a well-formed graph: an input without a type would panic in its parser).
fn check_contract(proto: &pb::ModelProto) -> Result<(), String> {
    let graph = proto
        .graph
        .as_ref()
        .filter(|g| !g.node.is_empty() || !g.output.is_empty())
        .ok_or("not an ONNX model (it has no graph)")?;
    let expected = format!(
        "expected inputs `{POINTS_INPUT}` f32 [B, N, 3] and `{LABEL_INPUT}` f32 [B, {LABELS}], output `{SCORES_OUTPUT}` f32 [B, N]"
    );
    let initialised: Vec<&str> = graph.initializer.iter().map(|t| t.name.as_str()).collect();
    // Before IR version 4 the initialisers were listed as inputs too: they are not inputs.
    let inputs: Vec<&pb::ValueInfoProto> = graph
        .input
        .iter()
        .filter(|i| !initialised.contains(&i.name.as_str()))
        .collect();
    let names = |list: &mut dyn Iterator<Item = &pb::ValueInfoProto>| {
        list.map(|v| format!("`{}`", v.name))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mut names_ok = inputs.len() == 2
        && [POINTS_INPUT, LABEL_INPUT]
            .iter()
            .all(|n| inputs.iter().any(|i| i.name == *n));
    names_ok &= graph.output.iter().any(|o| o.name == SCORES_OUTPUT);
    if !names_ok {
        return Err(format!(
            "the graph has inputs [{}] and outputs [{}]; {expected}",
            names(&mut inputs.iter().copied()),
            names(&mut graph.output.iter())
        ));
    }
    let produced = |name: &str| {
        graph
            .node
            .iter()
            .any(|n| n.output.iter().any(|o| o == name))
            || graph.input.iter().any(|i| i.name == name)
            || initialised.contains(&name)
    };
    if let Some(o) = graph.output.iter().find(|o| !produced(&o.name)) {
        return Err(format!(
            "the graph's output `{}` is computed by no node",
            o.name
        ));
    }
    let input = |name: &str| inputs.iter().copied().find(|v| v.name == name);
    let output = graph.output.iter().find(|v| v.name == SCORES_OUTPUT);
    // (value, rank, the fixed size of its last axis, if the contract fixes one)
    let checks = [
        (input(POINTS_INPUT), 3, Some(3)),
        (input(LABEL_INPUT), 2, Some(LABELS)),
        (output, 2, None),
    ];
    for (value, rank, last) in checks {
        let Some(value) = value else { continue };
        let Some(pb::type_proto::Value::TensorType(t)) =
            value.r#type.as_ref().and_then(|t| t.value.as_ref())
        else {
            return Err(format!("`{}` has no tensor type; {expected}", value.name));
        };
        if t.elem_type != pb::tensor_proto::DataType::Float as i32 {
            return Err(format!(
                "`{}` has element type {}, not f32; {expected}",
                value.name,
                pb::tensor_proto::DataType::from_i32(t.elem_type)
                    .map_or(format!("#{}", t.elem_type), |d| format!("{d:?}"))
            ));
        }
        // A graph may leave its shapes undeclared: tract then infers them from the inputs.
        let Some(shape) = &t.shape else { continue };
        let fixed = |d: &pb::tensor_shape_proto::Dimension| match &d.value {
            Some(pb::tensor_shape_proto::dimension::Value::DimValue(v)) => Some(*v),
            _ => None,
        };
        let last_ok = match (last, shape.dim.last().and_then(fixed)) {
            (Some(want), Some(got)) => got == want as i64,
            _ => true,
        };
        if shape.dim.len() != rank || !last_ok {
            let dims: Vec<String> = shape
                .dim
                .iter()
                .map(|d| match &d.value {
                    Some(pb::tensor_shape_proto::dimension::Value::DimValue(v)) => v.to_string(),
                    Some(pb::tensor_shape_proto::dimension::Value::DimParam(p)) => p.clone(),
                    None => "?".into(),
                })
                .collect();
            return Err(format!(
                "`{}` has shape [{}]; {expected}",
                value.name,
                dims.join(", ")
            ));
        }
    }
    Ok(())
}

/// Parses the checked graph with tract and types it for the contract's inputs, with B and N
/// free unless the graph fixes them.
fn build(proto: &pb::ModelProto, dir: Option<&str>) -> TractResult<Graph> {
    let parsed = tract_onnx::onnx().parse(proto, dir)?;
    if !parsed.unresolved_inputs.is_empty() {
        bail!(
            "the graph uses values nothing defines: {:?}",
            parsed.unresolved_inputs
        );
    }
    let mut model = parsed.model;
    let slot = |name: &str| -> TractResult<usize> {
        model
            .input_outlets()?
            .iter()
            .position(|o| model.node(o.node).name == name)
            .with_context(|| format!("no input `{name}`"))
    };
    let (points_slot, label_slot) = (slot(POINTS_INPUT)?, slot(LABEL_INPUT)?);
    // Each axis as the graph declares it: a fixed size, a symbol it names (kept, so that its
    // internal shape annotations still agree), or nothing (a fresh symbol).
    let declared = model.input_fact(points_slot)?.shape.clone();
    let axis = |index: usize, prefix: &str| -> Axis {
        let dim = declared.dims().nth(index).and_then(|d| d.concretize());
        let fresh = || model.symbols.new_with_prefix(prefix).to_dim();
        match dim.as_ref().map(|d| (d.to_usize(), d)) {
            Some((Ok(v), _)) => Axis {
                fixed: Some(v),
                typed: fresh(),
            },
            Some((Err(_), TDim::Sym(s))) => Axis {
                fixed: None,
                typed: s.to_dim(),
            },
            _ => Axis {
                fixed: None,
                typed: fresh(),
            },
        }
    };
    let (batch, points) = (axis(0, "B"), axis(1, "N"));
    if batch.fixed == Some(0) || points.fixed == Some(0) {
        bail!("`{POINTS_INPUT}` is declared with an empty axis: {declared:?}");
    }
    let scores = model
        .output_outlets()?
        .iter()
        .position(|o| model.outlet_label(*o) == Some(SCORES_OUTPUT))
        .context("no output `scores`")?;
    // Only `scores` is computed, whatever else the graph outputs.
    let wanted = model.output_outlets()?[scores];
    model.set_output_outlets(&[wanted])?;
    let typed = |batch: &Axis, points: &Axis| -> TractResult<TypedModel> {
        let mut model = model.clone();
        let (b, n) = (batch.typed.clone(), points.typed.clone());
        model.set_input_fact(
            points_slot,
            InferenceFact::dt_shape(f32::datum_type(), [b.clone(), n, 3.into()]),
        )?;
        model.set_input_fact(
            label_slot,
            InferenceFact::dt_shape(f32::datum_type(), [b, LABELS.to_dim()]),
        )?;
        model
            .into_typed()
            .context("cannot type the graph for the contract's inputs")?
            .into_decluttered()
    };
    // Fixed axes are typed as symbols too when the graph allows it (graspbed enforces the
    // sizes itself): tract 0.22 fails to declutter some fully concrete graphs (a broadcast
    // label concatenated to the points, as in the fixed-shape test model) that it handles
    // when the shapes are symbolic and only later made concrete.
    let (typed, batch, points) = match typed(&batch, &points) {
        Ok(t) => (t, batch, points),
        Err(symbolic) if batch.fixed.is_some() || points.fixed.is_some() => {
            // A graph whose inner shapes depend on its fixed sizes: type it with them.
            let concrete = |a: &Axis| Axis {
                fixed: a.fixed,
                typed: a.fixed.map_or(a.typed.clone(), |v| v.to_dim()),
            };
            let (batch, points) = (concrete(&batch), concrete(&points));
            let t = typed(&batch, &points)
                .with_context(|| format!("with symbolic shapes: {symbolic:#}"))?;
            (t, batch, points)
        }
        Err(e) => return Err(e),
    };
    let fact = typed.output_fact(0)?;
    if fact.datum_type != f32::datum_type() || fact.rank() != 2 {
        bail!("`{SCORES_OUTPUT}` comes out as {fact:?} for points [B, N, 3]; expected f32 [B, N]");
    }
    Ok(Graph {
        typed,
        batch,
        points,
        points_slot,
        label_slot,
    })
}

impl AffordanceModel for OnnxModel {
    fn metadata(&self) -> ModelMetadata {
        self.metadata.clone()
    }

    /// One input channel per label of the 18: a free label has none.
    fn open_vocabulary(&self) -> bool {
        false
    }

    fn predict(&self, input: &ModelInput) -> Result<Vec<f32>, ModelError> {
        self.predict_batch(std::slice::from_ref(input))
            .pop()
            .unwrap_or_else(|| Err(ModelError::Failed("no prediction".into())))
    }

    /// Groups the inputs by cloud size and runs each group in batches of at most
    /// [`MAX_BATCH`] clouds (or the graph's fixed batch size).
    fn predict_batch(&self, inputs: &[ModelInput]) -> Vec<Result<Vec<f32>, ModelError>> {
        let mut results: Vec<Option<Result<Vec<f32>, ModelError>>> = vec![None; inputs.len()];
        let mut groups: BTreeMap<usize, Vec<(usize, [f32; LABELS])>> = BTreeMap::new();
        for (i, input) in inputs.iter().enumerate() {
            let n = input.points.len();
            match self
                .check_size(n)
                .and_then(|_| self.label_row(input.instruction))
            {
                // Nothing to score: tract is not asked to run on an empty tensor.
                Ok(_) if n == 0 => results[i] = Some(Ok(Vec::new())),
                Ok(row) => groups.entry(n).or_default().push((i, row)),
                Err(e) => results[i] = Some(Err(e)),
            }
        }
        let chunk = self.graph.batch.fixed.unwrap_or(MAX_BATCH);
        for members in groups.values() {
            for part in members.chunks(chunk) {
                let clouds: Vec<&[[f32; 3]]> =
                    part.iter().map(|(i, _)| inputs[*i].points).collect();
                let labels: Vec<[f32; LABELS]> = part.iter().map(|(_, row)| *row).collect();
                match self.run(&clouds, &labels) {
                    Ok(rows) => {
                        for ((i, _), row) in part.iter().zip(rows) {
                            results[*i] = Some(Ok(row));
                        }
                    }
                    Err(e) => {
                        for (i, _) in part {
                            results[*i] = Some(Err(e.clone()));
                        }
                    }
                }
            }
        }
        results
            .into_iter()
            .map(|r| r.unwrap_or_else(|| Err(ModelError::Failed("no prediction".into()))))
            .collect()
    }
}

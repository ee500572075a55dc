//! `graspbed annotate`: a labelled object folder from a mesh that has no labels.

use std::path::PathBuf;

use anyhow::{Context, bail};
use clap::Args;

use super::line;
use crate::asset::annotate::{Region, paint_regions, write_labelled_object};
use crate::asset::{Category, ObjectAsset, Want, arg_path};

/// `graspbed annotate`.
#[derive(Args)]
pub struct AnnotateArgs {
    /// The mesh file or object folder to label.
    mesh: PathBuf,
    /// The labelled object folder to write (object.toml, mesh.ply, one heat map per label).
    #[arg(long)]
    out: PathBuf,
    /// Transfer labels from a labelled cloud of the same shape (same frame up to translation
    /// and scale): a graspbed NPZ sample, a PLY with label properties, or a 3D AffordanceNet
    /// pickle (`full_shape_*_data.pkl` or `partial_*_data.pkl`, protocol 2-5, NumPy 1 or 2;
    /// the entry chosen with --shape-id; its `semantic class` is the category unless
    /// --category says otherwise).
    #[arg(long, value_name = "FILE")]
    from_cloud: Option<PathBuf>,
    /// The entry (`shape_id`) of a 3D AffordanceNet pickle to transfer from; may be left out
    /// when the file holds one entry.
    #[arg(long, value_name = "ID")]
    shape_id: Option<String>,
    /// The view of a partial-view pickle entry (a key of its `partial` dict); may be left out
    /// when the entry has one view.
    #[arg(long, value_name = "VIEW")]
    view: Option<String>,
    /// Vertices farther than this from every cloud point get no label, as a fraction of the
    /// mesh's bounding-box diagonal.
    #[arg(long, default_value_t = 0.05)]
    cutoff: f32,
    /// Paint LABEL:box:X0,Y0,Z0,X1,Y1,Z1, LABEL:sphere:X,Y,Z,R or
    /// LABEL:cylinder:X0,Y0,Z0,X1,Y1,Z1,R (mesh frame, metres; repeatable; applied last).
    /// LABEL is one of the 18 or a free label (a lower-case name such as `hang`), written as
    /// a vertex property of that name after the 18.
    #[arg(long = "region", value_name = "LABEL:VOLUME:NUMBERS")]
    regions: Vec<Region>,
    /// Start from a model's scores for every label of --category (e.g. `geometric`).
    #[arg(long, value_name = "SPEC")]
    from_model: Option<String>,
    /// The object's 3D AffordanceNet class, written to object.toml.
    #[arg(long)]
    category: Option<String>,
    /// The object's name (default: the mesh's).
    #[arg(long)]
    name: Option<String>,
}

pub fn annotate(a: AnnotateArgs, out: &mut String) -> anyhow::Result<()> {
    if a.from_cloud.is_none() && a.regions.is_empty() && a.from_model.is_none() {
        bail!(
            "say where the labels come from: --from-cloud FILE, --region ... or --from-model SPEC"
        );
    }
    let category = a
        .category
        .as_deref()
        .map(|c| {
            Category::parse(c).ok_or_else(|| {
                anyhow::anyhow!(
                    "`{c}` is not a 3D AffordanceNet class (one of: {})",
                    Category::ALL.map(Category::name).join(", ")
                )
            })
        })
        .transpose()?;
    let source = arg_path(&a.mesh, Want::FolderWithOrFile("object.toml"));
    let object = ObjectAsset::load(&source)?;
    let cloud = a
        .from_cloud
        .as_ref()
        .map(|file| {
            crate::data::labelled_cloud::read(file, a.shape_id.as_deref(), a.view.as_deref())
                .map(|c| (file, c))
        })
        .transpose()?;
    // An explicit --category wins over the object's and over the cloud file's class.
    let category = category
        .or(object.category)
        .or(cloud.as_ref().and_then(|(_, c)| c.category));
    let mesh = &object.mesh;
    let mut labels = None;
    if let Some(spec) = &a.from_model {
        let Some(category) = category else {
            bail!(
                "--from-model needs --category: the model is asked about each label of the class"
            );
        };
        let model = crate::affordance::model::Model::from_spec(spec)?;
        labels = Some(
            crate::affordance::vertex_scores::score_vertices(&model, &object, category)
                .map_err(|e| anyhow::anyhow!("--from-model {spec}: {e}"))?,
        );
        line(
            out,
            format!("scored {} vertices with `{spec}`", mesh.vertices.len()),
        );
    }
    if let Some((file, cloud)) = cloud {
        let (lo, hi) = mesh.aabb();
        let mut aligned = if cloud.in_mesh_frame {
            cloud
        } else {
            crate::asset::annotate::LabelledCloud {
                points: crate::data::labelled_cloud::align_to_mesh(&cloud.points, &object),
                in_mesh_frame: true,
                ..cloud
            }
        };
        if aligned.normals.is_empty() {
            aligned.normals =
                crate::data::labelled_cloud::normals_from_mesh(&aligned.points, &object);
        }
        let cutoff = a.cutoff * lo.distance(hi);
        let (transferred, coverage) = crate::asset::annotate::transfer_nearest(
            mesh,
            &aligned,
            cutoff,
            crate::asset::annotate::ANNOTATE_BLEND,
        );
        line(
            out,
            format!(
                "transferred {} from {}: {} of {} vertices covered ({:.1} %) within {:.1} mm",
                transferred.carried_names().join(", "),
                file.display(),
                coverage.covered,
                coverage.vertices,
                100.0 * coverage.fraction(),
                cutoff * 1e3
            ),
        );
        labels = Some(match labels {
            // Transferred labels replace a model's for the labels the cloud carries.
            Some(mut base) => {
                for l in &transferred.present {
                    for (row, t) in base.scores.iter_mut().zip(&transferred.scores) {
                        row[l.channel()] = t[l.channel()];
                    }
                    if !base.present.contains(l) {
                        base.present.push(*l);
                    }
                }
                base.present.sort();
                for (name, column) in transferred.free.properties() {
                    base.free.set(&name, column);
                }
                base
            }
            None => transferred,
        });
    }
    let painted = paint_regions(&mesh.vertices, &a.regions, &mut labels);
    for (r, n) in a.regions.iter().zip(&painted) {
        line(out, format!("region {}: {n} vertices painted", r.label));
    }
    let labels = labels.context("no labels were produced")?;
    let name = a.name.unwrap_or_else(|| object.name.clone());
    let note = format!("written by `graspbed annotate` from {}", source.display());
    let toml = write_labelled_object(&a.out, &name, category, mesh, &labels, &note)?;
    // One heat map per label, rendered from the written folder, to check the result by eye.
    let written = ObjectAsset::load(&a.out)?;
    for label in &written
        .labels
        .as_ref()
        .map_or(vec![], |l| l.present.clone())
    {
        let png = a.out.join(format!("heat_{}.png", label.name()));
        let options = crate::data::render::RenderOptions {
            label: Some(*label),
            ..Default::default()
        };
        crate::data::render::render_object(&a.out, &options, &png)?;
    }
    line(
        out,
        format!(
            "wrote {} ({} labels: {}) and one heat_<label>.png per label of the 18",
            toml.display(),
            labels.carried_names().len(),
            labels.carried_names().join(", ")
        ),
    );
    Ok(())
}

//! `spacetime demo`: the main job on built-in examples, no input files. The still bar's
//! alpha sweep (paper Fig. 3) and the bending bar edited with the 3D+t weights beside
//! the comparison weightings (paper Fig. 4): frames, filmstrips and a report.

use crate::commands::render::{stage_png, strip};
use crate::input::create_output_dir;
use anyhow::Result;
use serde_json::json;
use spacetime_arap::{quiet, run_edit, EditFile, EditReport, ResolvedEdit};
use spacetime_geometry::{fixtures, Sequence};
use spacetime_io::{FrameWriteOptions, Outputs};
use spacetime_viz::{line_plot, Series, YScale};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Arguments of `spacetime demo`.
#[derive(clap::Args)]
#[command(after_help = "Example:\n  spacetime demo --out spacetime-demo/")]
pub struct Args {
    /// Output directory.
    #[arg(long, default_value = "spacetime-demo")]
    out: PathBuf,
}

/// Runs the edit `file` (the edit file's JSON) on `seq`.
fn edit(seq: &Sequence, file: serde_json::Value) -> Result<(Sequence, EditReport)> {
    let file: EditFile = serde_json::from_value(file)?;
    let e = ResolvedEdit::resolve(file, seq.n_frames(), |k| seq.frame(k).to_vec())?;
    let out = run_edit(seq, &e, &mut quiet)?;
    Ok((Sequence::new(seq.surface().clone(), out.frames)?.with_times(seq.times().to_vec())?, out.report))
}

/// Stages `seq` as `dir/name/0000.obj, ...`.
fn save(outputs: &mut Outputs, dir: &Path, name: &str, seq: &Sequence) -> Result<()> {
    let names: Vec<String> = (0..seq.n_frames()).map(|k| format!("{k:04}.obj")).collect();
    outputs.add_frames_by_name(&dir.join(name), &names, seq, &FrameWriteOptions::default())?;
    Ok(())
}

/// Strengths of the demo's smoothing sweep (sigma in frames for the temporal filter).
const SWEEP: [f64; 8] = [0.05, 0.1, 0.2, 0.35, 0.5, 1.0, 2.0, 4.0];

/// The smoothing part: a wobbling sphere with noise, smoothed per frame, temporally and
/// in 3D+t over a sweep; a filmstrip of each method's best, coloured by the error to
/// the clean sequence, and the error against strength.
fn smoothing_part(outputs: &mut Outputs, out: &Path, size: (u32, u32)) -> Result<Vec<serde_json::Value>> {
    use spacetime_smooth::{add_noise, rms_error, smooth, smooth_per_frame, smooth_temporal, Alpha, SmoothOptions};
    let clean = fixtures::wobbling_icosphere(4, 12);
    let noisy = add_noise(&clean, 0.003, 1)?;
    save(outputs, out, "smoothing/noisy", &noisy)?;
    let three_d = |s: f64| {
        smooth(&noisy, &SmoothOptions { strength: s, ..SmoothOptions::new(Alpha::Relative(3.0)) }).map(|r| r.0)
    };
    type Method<'a> = (&'a str, Box<dyn Fn(f64) -> Result<Sequence, spacetime_smooth::SmoothError> + 'a>);
    let methods: Vec<Method> = vec![
        ("per-frame", Box::new(|s| smooth_per_frame(&noisy, s))),
        ("temporal", Box::new(|s| smooth_temporal(&noisy, s))),
        ("3D+t a=3", Box::new(three_d)),
    ];
    let mut series = Vec::new();
    let mut rows = vec![("clean".to_string(), clean.clone()), ("noisy".to_string(), noisy.clone())];
    let mut summary = Vec::new();
    for (label, run) in &methods {
        let results: Vec<(f64, Sequence)> =
            SWEEP.iter().map(|&s| run(s).map(|r| (s, r))).collect::<Result<_, spacetime_smooth::SmoothError>>()?;
        let errors: Vec<(f64, f64)> = results.iter().map(|(s, r)| (*s, rms_error(r, &clean))).collect();
        let (best, _) = errors.iter().enumerate().min_by(|a, b| a.1 .1.total_cmp(&b.1 .1)).unwrap_or((0, &(0.0, 0.0)));
        summary.push(json!({"experiment": "smoothing (wobbling sphere, 2,562 vertices, noise 0.003)", "method": label,
            "best_parameter": errors[best].0, "best_rms_error": errors[best].1, "sweep": errors}));
        series.push(Series { label: label.to_string(), points: errors });
        rows.push((format!("{label} best"), results[best].1.clone()));
    }
    save(outputs, out, "smoothing/3dt-best", &rows[rows.len() - 1].1)?;
    summary.push(json!({"experiment": "smoothing (wobbling sphere, 2,562 vertices, noise 0.003)", "method": "noisy",
        "best_rms_error": rms_error(&noisy, &clean)}));
    let refs: Vec<(String, &Sequence)> = rows.iter().map(|(l, s)| (l.clone(), s)).collect();
    stage_png(outputs, &out.join("smoothing.png"), &strip(&refs, &[0, 3, 6, 9, 11], 150))?;
    stage_png(
        outputs,
        &out.join("plots/smoothing-error.png"),
        &line_plot(
            "RMS error to the clean sequence / diagonal",
            "strength s (temporal: sigma in frames)",
            "error (log)",
            &series,
            YScale::Log,
            size,
        )?,
    )?;
    Ok(summary)
}

/// Runs `spacetime demo`.
pub fn run(args: Args) -> Result<()> {
    let started = Instant::now();
    let out = &args.out;
    // Every file staged before any is in place: the demo is written all or none.
    let mut staged = Outputs::new();
    let outputs = &mut staged;
    create_output_dir(outputs, out, "the demo")?;
    let (bottom, top) = fixtures::bar_end_rings();
    let roi: Vec<usize> = (0..fixtures::bar(1).n_vertices()).filter(|i| !bottom.contains(i)).collect();
    let mut summary = Vec::new();
    let (mut energy, mut moves, mut profile) = (Vec::new(), Vec::new(), Vec::new());
    let series = |label: String, ys: &[f64], x0: f64| Series {
        label,
        points: ys.iter().enumerate().map(|(i, &y)| (x0 + i as f64, y)).collect(),
    };
    // Fig. 3: 5 identical frames, the top ring of the last frame moved 3 units.
    let still = fixtures::bar(5);
    save(outputs, out, "still-bar/input", &still)?;
    let mut rows = vec![("input".to_string(), still.clone())];
    for alpha in [0.1, 10.0, 1000.0] {
        let (s, r) = edit(
            &still,
            json!({"keyframe": 4, "alpha": alpha, "roi": {"vertices": roi}, "tolerance": 1e-4, "max_iterations": 3000,
                "handles": [{"select": {"vertices": top}, "translate": [3.0, 0.0, 0.0]}]}),
        )?;
        save(outputs, out, &format!("still-bar/alpha-{alpha}"), &s)?;
        let mean: Vec<f64> = (0..5)
            .map(|k| {
                s.frame(k).iter().zip(still.frame(k)).map(|(a, b)| (a - b).norm()).sum::<f64>() / s.n_vertices() as f64
            })
            .collect();
        energy.push(series(format!("alpha {alpha}"), &r.energy, 0.0));
        moves.push(series(format!("alpha {alpha}"), &r.max_displacement, 1.0));
        profile.push(series(format!("alpha {alpha}"), &mean, 0.0));
        summary.push(json!({"experiment": "still bar (Fig. 3)", "alpha": alpha, "iterations": r.iterations,
            "converged": r.converged, "energy": r.energy.last(), "mean_displacement_per_frame": mean}));
        rows.push((format!("alpha {alpha}"), s));
    }
    let refs: Vec<(String, &Sequence)> = rows.iter().map(|(l, s)| (l.clone(), s)).collect();
    stage_png(outputs, &out.join("fig3-alpha-sweep.png"), &strip(&refs, &[0, 1, 2, 3, 4], 150))?;
    create_output_dir(outputs, &out.join("plots"), "the plots")?;
    let size = (640, 400);
    stage_png(
        outputs,
        &out.join("plots/energy.png"),
        &line_plot("ARAP energy per iteration", "iteration", "energy (log)", &energy, YScale::Log, size)?,
    )?;
    stage_png(
        outputs,
        &out.join("plots/max-displacement.png"),
        &line_plot("largest displacement per iteration", "iteration", "max |p' - p| (log)", &moves, YScale::Log, size)?,
    )?;
    stage_png(
        outputs,
        &out.join("plots/propagation.png"),
        &line_plot(
            "propagation: mean displacement per frame",
            "frame",
            "mean |x' - x|",
            &profile,
            YScale::Linear,
            size,
        )?,
    )?;
    // Fig. 4: the bending bar, key frame in the middle, its top ring pushed sideways.
    let bending = fixtures::bending_bar(9);
    save(outputs, out, "bending-bar/input", &bending)?;
    let mut rows = vec![("input".to_string(), bending.clone())];
    for (label, weights) in
        [("dec a=1", "dec"), ("uniform", "uniform"), ("gaussian", "gaussian-temporal"), ("per-frame", "per-frame")]
    {
        let (s, r) = edit(
            &bending,
            json!({"keyframe": 4, "alpha": 1.0, "weights": weights, "roi": {"vertices": roi},
                "handles": [{"select": {"vertices": top}, "translate": [0.0, 0.0, 2.5]}]}),
        )?;
        save(outputs, out, &format!("bending-bar/{weights}"), &s)?;
        summary.push(json!({"experiment": "bending bar (Fig. 4)", "weights": weights, "iterations": r.iterations,
            "converged": r.converged, "energy": r.energy.last()}));
        rows.push((label.to_string(), s));
    }
    let refs: Vec<(String, &Sequence)> = rows.iter().map(|(l, s)| (l.clone(), s)).collect();
    stage_png(outputs, &out.join("fig4-weightings.png"), &strip(&refs, &[0, 2, 4, 6, 8], 150))?;
    // The browser viewer of the 3D+t edit of Fig. 4 beside its input.
    let page = crate::commands::view::view_page(
        (&bending, Path::new("bending-bar/input")),
        Some((&rows[1].1, Path::new("bending-bar/dec"))),
        spacetime_viz::ViewerColour::Displacement,
    )?;
    outputs.add(&out.join("view.html"), page.as_bytes())?;
    summary.extend(smoothing_part(outputs, out, size)?);
    let report = json!({"runs": summary, "seconds": started.elapsed().as_secs_f64()});
    outputs.add(&out.join("report.json"), serde_json::to_string_pretty(&report)?.as_bytes())?;
    staged.commit()?;
    println!(
        "wrote {0}/fig3-alpha-sweep.png, {0}/fig4-weightings.png, {0}/smoothing.png, {0}/plots/, the frames, {0}/view.html (open it in a browser) and {0}/report.json in {1:.1} s",
        out.display(),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

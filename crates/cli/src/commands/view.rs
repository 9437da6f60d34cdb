//! `spacetime view`: one self-contained HTML page that plays a sequence in the browser.

use crate::input::{load_with_compare, SequenceArgs};
use anyhow::Result;
use spacetime_geometry::Sequence;
use spacetime_io::{write_atomic, Inputs};
use spacetime_viz::{viewer_html, ViewedSequence, ViewerColour, ViewerError};
use std::path::{Path, PathBuf};

/// Arguments of `spacetime view`.
#[derive(clap::Args)]
#[command(
    after_help = "Example:\n  spacetime view bar/ --compare edited/ --out view.html\n\nThe page plays at the frame times (--fps or --times set them), opens offline from file://,\nand `view.html#frame=N&paused=1` opens it at frame N, paused. Keys: space plays or pauses,\nleft and right step, e shows edges, r resets the camera."
)]
pub struct Args {
    #[command(flatten)]
    input: SequenceArgs,
    /// A second sequence with the same triangles and frame count, shown beside the first
    /// (or overlaid), coloured by its displacement from it.
    #[arg(long)]
    compare: Option<PathBuf>,
    /// What the mesh is coloured by: the displacement (from the first sequence, or from
    /// frame 0 with one sequence) on viridis, or nothing.
    #[arg(long, value_enum, default_value = "displacement")]
    color: Colour,
    /// Output .html or .htm (written atomically).
    #[arg(long)]
    out: PathBuf,
}

#[derive(clap::ValueEnum, Clone, Copy)]
enum Colour {
    Displacement,
    None,
}

/// Runs `spacetime view`.
pub fn run(args: Args) -> Result<()> {
    let mut inputs = Inputs::default();
    let (first, compared) = load_with_compare(&args.input, args.compare.as_deref(), &mut inputs)?;
    inputs.check_output_file(&args.out, &spacetime_viz::HTML_FORMAT, "a viewer page")?;
    let colour = match args.color {
        Colour::Displacement => ViewerColour::Displacement,
        Colour::None => ViewerColour::None,
    };
    let second = compared.as_ref().zip(args.compare.as_deref());
    write_view(&args.out, (&first, &args.input.seq), second, colour)?;
    println!(
        "wrote {} ({} frame{} of {} vertices{}); open it in a browser",
        args.out.display(),
        first.n_frames(),
        if first.n_frames() == 1 { "" } else { "s" },
        first.n_vertices(),
        if compared.is_some() { ", two sequences" } else { "" }
    );
    Ok(())
}

/// Writes the viewer page of `first` (and `second`, compared) to `out`, atomically; each
/// sequence is named by its path.
pub fn write_view(
    out: &Path,
    first: (&Sequence, &Path),
    second: Option<(&Sequence, &Path)>,
    colour: ViewerColour,
) -> Result<()> {
    write_atomic(out, view_page(first, second, colour)?.as_bytes())?;
    Ok(())
}

/// The viewer page of `first` (and `second`, compared), each named by its path.
pub fn view_page(
    first: (&Sequence, &Path),
    second: Option<(&Sequence, &Path)>,
    colour: ViewerColour,
) -> Result<String> {
    let name = |p: &Path| p.display().to_string();
    let (a_name, b_name) = (name(first.1), second.map(|s| name(s.1)));
    let a = ViewedSequence { sequence: first.0, name: &a_name };
    let b = second.zip(b_name.as_deref()).map(|((sequence, _), name)| ViewedSequence { sequence, name });
    let page = viewer_html(&a, b.as_ref(), colour, &a_name).map_err(|e| {
        // A mismatch is the compared sequence's; anything else is the page's as a whole,
        // named by its first sequence.
        let at = match (&e, second) {
            (ViewerError::Compare(_), Some((_, path))) => path,
            _ => first.1,
        };
        anyhow::anyhow!("{}: {e}", at.display())
    })?;
    Ok(page)
}

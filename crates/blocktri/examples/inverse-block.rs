//! Writes block (I, J) of the inverse of a symmetric block-tridiagonal matrix by
//! Meurant's formulas (paper Prop. 4.4), without forming the inverse:
//!
//! ```text
//! cargo run --release -p spacetime-blocktri --example inverse-block -- A.mtx --blocks K --block I,J --out B.mtx
//! ```
//!
//! The input is a Matrix Market file (coordinate, real, symmetric or general) with K
//! diagonal blocks; I and J are 0-based. The output is the dense block in Matrix
//! Market array format. A singular matrix is exit code 1 and a message saying so.

use anyhow::{bail, Context, Result};
use spacetime_blocktri::{BlockTridiagonal, Meurant};
use std::io::Write;
use std::path::PathBuf;

struct Args {
    input: PathBuf,
    blocks: usize,
    block: (usize, usize),
    out: PathBuf,
}

fn parse() -> Result<Args> {
    let mut input = None;
    let (mut blocks, mut block, mut out) = (None, None, None);
    let mut it = std::env::args().skip(1);
    while let Some(a) = it.next() {
        match a.as_str() {
            "--blocks" => {
                blocks = Some(it.next().context("--blocks needs a value")?.parse().context("--blocks: not a count")?)
            }
            "--block" => {
                let v = it.next().context("--block needs I,J")?;
                let (i, j) = v.split_once(',').context("--block wants I,J (0-based), for instance 0,3")?;
                block = Some((i.trim().parse().context("--block: I")?, j.trim().parse().context("--block: J")?));
            }
            "--out" => out = Some(PathBuf::from(it.next().context("--out needs a path")?)),
            "-h" | "--help" => {
                println!("usage: inverse-block A.mtx --blocks K --block I,J --out B.mtx");
                std::process::exit(0);
            }
            s if s.starts_with('-') => bail!("unknown option {s}"),
            s => input = Some(PathBuf::from(s)),
        }
    }
    Ok(Args {
        input: input.context("missing the input matrix A.mtx")?,
        blocks: blocks.context("missing --blocks K")?,
        block: block.context("missing --block I,J")?,
        out: out.context("missing --out B.mtx")?,
    })
}

fn run() -> Result<()> {
    let args = parse()?;
    let tri: sprs::TriMat<f64> = sprs::io::read_matrix_market(&args.input)
        .with_context(|| format!("{}: not a readable Matrix Market coordinate file", args.input.display()))?;
    let a: sprs::CsMat<f64> = tri.to_csr();
    if args.blocks == 0 || a.rows() % args.blocks != 0 {
        bail!("{}: dimension {} is not divisible into {} blocks", args.input.display(), a.rows(), args.blocks);
    }
    let n = a.rows() / args.blocks;
    let m = BlockTridiagonal::from_csr(a.view(), n).with_context(|| format!("{}", args.input.display()))?;
    let (i, j) = args.block;
    if i >= args.blocks || j >= args.blocks {
        bail!("block ({i}, {j}) does not exist: blocks are numbered 0..{}", args.blocks - 1);
    }
    let meurant = Meurant::new(&m).with_context(|| format!("{}", args.input.display()))?;
    let b = meurant.inverse_block(i, j)?;
    let mut text = format!(
        "%%MatrixMarket matrix array real general\n% block ({i}, {j}) of the inverse, by Meurant's U_i V_j\n{n} {n}\n"
    );
    for c in 0..n {
        for r in 0..n {
            text.push_str(&format!("{:e}\n", b[(r, c)]));
        }
    }
    let tmp = args.out.with_extension("mtx.partial");
    std::fs::File::create(&tmp)
        .and_then(|mut f| f.write_all(text.as_bytes()).and_then(|_| f.sync_all()))
        .with_context(|| format!("cannot write {}", tmp.display()))?;
    std::fs::rename(&tmp, &args.out).with_context(|| format!("cannot write {}", args.out.display()))?;
    println!("wrote block ({i}, {j}), {n} x {n}, to {}", args.out.display());
    Ok(())
}

fn main() {
    if let Err(e) = run() {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}

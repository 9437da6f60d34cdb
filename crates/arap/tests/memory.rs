//! A 4D edit too large for the memory it may take is refused before its frame factors
//! and its iterations' buffers allocate, each with a figure no larger than what the
//! edit allocates (counted here by the allocator). The memory limit is read by the whole
//! process, so each limited run is a child process of this test binary.

use spacetime_arap::edit::{EditFile, ResolvedEdit};
use spacetime_arap::{quiet, run_edit, ArapError};
use spacetime_blocktri::memory::LIMIT_VARIABLE;
use spacetime_blocktri::BlockTriError;
use spacetime_geometry::fixtures;
use std::alloc::{GlobalAlloc, Layout, System};
use std::process::Command;
use std::sync::atomic::{AtomicUsize, Ordering};

/// The system allocator, counting the bytes live and their peak.
struct Counting;

static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            let live = LIVE.fetch_add(layout.size(), Ordering::Relaxed) + layout.size();
            PEAK.fetch_max(live, Ordering::Relaxed);
        }
        p
    }

    unsafe fn dealloc(&self, p: *mut u8, layout: Layout) {
        unsafe { System.dealloc(p, layout) };
        LIVE.fetch_sub(layout.size(), Ordering::Relaxed);
    }

    unsafe fn realloc(&self, p: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let q = unsafe { System.realloc(p, layout, new_size) };
        if !q.is_null() {
            if new_size >= layout.size() {
                let live = LIVE.fetch_add(new_size - layout.size(), Ordering::Relaxed) + new_size - layout.size();
                PEAK.fetch_max(live, Ordering::Relaxed);
            } else {
                LIVE.fetch_sub(layout.size() - new_size, Ordering::Relaxed);
            }
        }
        q
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

/// Set in the child processes: run the edit and print its outcome.
const CHILD: &str = "SPACETIME_ARAP_MEMORY_CHILD";

/// The edit: 12 frames of the ellipsoid at 642 vertices, the key frame in the middle,
/// one vertex moved. Its outcome: `Ok` or the error.
fn the_edit() -> Result<(), ArapError> {
    let seq = fixtures::breathing_ellipsoid_subdivided(3, 12);
    let file =
        EditFile::from_json(r#"{"keyframe": 6, "handles": [{"select": {"vertices": [0]}, "translate": [0.1, 0, 0]}]}"#)
            .unwrap();
    let edit = ResolvedEdit::resolve(file, seq.n_frames(), |k| seq.frame(k).to_vec()).unwrap();
    run_edit(&seq, &edit, &mut quiet).map(|_| ())
}

/// The edit in a child limited to `limit` bytes: `None` where it ran, else the
/// refusal's `(what, needed)`.
fn in_child(limit: u64) -> Option<(String, u64)> {
    let out = Command::new(std::env::current_exe().unwrap())
        .args(["an_edit_too_large_for_the_memory_is_refused_before_it_allocates", "--exact", "--nocapture"])
        .env(LIMIT_VARIABLE, limit.to_string())
        .env(CHILD, "1")
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(out.status.success(), "child ({limit}) failed: {text}{}", String::from_utf8_lossy(&out.stderr));
    let outcome = text.lines().find_map(|l| l.strip_prefix("OUTCOME ")).unwrap_or_else(|| panic!("no outcome: {text}"));
    let (what, needed) = outcome.split_once('\t')?;
    Some((what.to_string(), needed.parse().unwrap()))
}

#[test]
fn an_edit_too_large_for_the_memory_is_refused_before_it_allocates() {
    if std::env::var_os(CHILD).is_some() {
        match the_edit() {
            Ok(()) => println!("OUTCOME ok"),
            Err(ArapError::Solve(BlockTriError::OutOfMemory { what, needed, available, .. })) => {
                assert_eq!(available, std::env::var(LIMIT_VARIABLE).unwrap().parse::<u64>().unwrap());
                println!("OUTCOME {what}\t{needed}");
            }
            Err(e) => panic!("{e}"),
        }
        return;
    }
    // What the edit takes beyond what was live before it, counted by the allocator (the
    // second run: the first sets up the thread pool).
    the_edit().unwrap();
    let before = LIVE.load(Ordering::SeqCst);
    PEAK.store(before, Ordering::SeqCst);
    the_edit().unwrap();
    let taken = (PEAK.load(Ordering::SeqCst) - before) as u64;
    let edit = "a 4D edit of 12 frames of 642 vertices: ";
    // At a third of it the iterations' buffers are refused, at a tenth the frame
    // factors of both systems together (frames 1-5 and 7-10: the ends and the key frame
    // are held); each figure is no more than what the edit takes.
    let (buffers, needed_b) = in_child(taken / 3).expect("an edit at a third of its memory ran");
    assert_eq!(
        buffers,
        format!("{edit}the buffers of its iterations (rotations, iterates, Anderson's window of 6, the global step's vectors)")
    );
    let (factors, needed_f) = in_child(taken / 10).expect("an edit at a tenth of its memory ran");
    assert!(factors.starts_with(&format!("{edit}the factors of 9 frames of 642 unknowns (about ")), "{factors}");
    assert!(needed_f < needed_b && needed_b <= taken, "{needed_f} and {needed_b} against {taken} bytes taken");
    // The buffers are the larger part of what the edit takes, beside the operator and
    // the factors.
    assert!(2 * needed_b >= taken, "{needed_b} against {taken}");
    // At each figure the check passes; a byte below, it refuses with the same figure.
    assert_eq!(in_child(needed_b), None);
    assert_eq!(in_child(needed_b - 1), Some((buffers, needed_b)));
    assert_eq!(in_child(needed_f - 1), Some((factors, needed_f)));
}

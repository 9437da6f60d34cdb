//! A writer that stops at its first error.
//!
//! `zip::ZipWriter` finishes the archive when it is dropped unfinished, and prints to
//! standard error where that fails: a `.npz` write that ran out of space printed
//! `ZipWriter drop failed: Io(... StorageFull ...)` in front of the command's own
//! one-line error. Behind [`FirstError`] the archive's last writes go nowhere once a
//! write has failed, so the drop finishes quietly; the temporary file they were bound
//! for is removed anyway.

use std::io::{Result, Seek, SeekFrom, Write};

/// `inner`, until one of its writes, flushes or seeks fails; from then on writes are
/// taken whole and seeks answered as if done, and `inner` is no longer touched.
pub(crate) struct FirstError<W> {
    inner: W,
    /// Whether a call to `inner` has failed.
    stopped: bool,
    /// The position the writes and seeks so far lead to.
    pos: u64,
    /// The furthest position written, for seeks from the end.
    end: u64,
}

impl<W: Write + Seek> FirstError<W> {
    /// `inner`, positioned where it is.
    pub(crate) fn new(mut inner: W) -> Result<Self> {
        let pos = inner.stream_position()?;
        Ok(Self { inner, stopped: false, pos, end: pos })
    }

    /// The inner writer; an error where this one has stopped.
    pub(crate) fn into_inner(self) -> Result<W> {
        match self.stopped {
            false => Ok(self.inner),
            true => Err(std::io::Error::other("an earlier write failed")),
        }
    }

    /// `result`, noting the stop where it is an error.
    fn watch<T>(&mut self, result: Result<T>) -> Result<T> {
        self.stopped |= result.is_err();
        result
    }

    /// The position moved to `pos`.
    fn moved(&mut self, pos: u64) -> u64 {
        self.pos = pos;
        self.end = self.end.max(pos);
        pos
    }
}

impl<W: Write + Seek> Write for FirstError<W> {
    fn write(&mut self, buf: &[u8]) -> Result<usize> {
        let written = match self.stopped {
            true => buf.len(),
            false => {
                let written = self.inner.write(buf);
                self.watch(written)?
            }
        };
        self.moved(self.pos + written as u64);
        Ok(written)
    }

    fn flush(&mut self) -> Result<()> {
        match self.stopped {
            true => Ok(()),
            false => {
                let flushed = self.inner.flush();
                self.watch(flushed)
            }
        }
    }
}

impl<W: Write + Seek> Seek for FirstError<W> {
    fn seek(&mut self, to: SeekFrom) -> Result<u64> {
        let pos = match self.stopped {
            true => {
                let before_start = || std::io::Error::other("seek before the start");
                match to {
                    SeekFrom::Start(p) => p,
                    SeekFrom::Current(d) => self.pos.checked_add_signed(d).ok_or_else(before_start)?,
                    SeekFrom::End(d) => self.end.checked_add_signed(d).ok_or_else(before_start)?,
                }
            }
            false => {
                let sought = self.inner.seek(to);
                self.watch(sought)?
            }
        };
        Ok(self.moved(pos))
    }

    fn stream_position(&mut self) -> Result<u64> {
        Ok(self.pos)
    }
}

#[cfg(test)]
mod tests {
    use super::FirstError;
    use std::cell::Cell;
    use std::io::{Cursor, Result, Seek, SeekFrom, Write};
    use std::rc::Rc;

    /// A cursor that fails every call after `limit` bytes, counting its calls.
    struct Full {
        cursor: Cursor<Vec<u8>>,
        limit: usize,
        calls: Rc<Cell<usize>>,
    }

    impl Write for Full {
        fn write(&mut self, buf: &[u8]) -> Result<usize> {
            self.calls.set(self.calls.get() + 1);
            if self.cursor.position() as usize + buf.len() > self.limit {
                return Err(std::io::Error::from(std::io::ErrorKind::StorageFull));
            }
            self.cursor.write(buf)
        }
        fn flush(&mut self) -> Result<()> {
            self.calls.set(self.calls.get() + 1);
            Ok(())
        }
    }

    impl Seek for Full {
        fn seek(&mut self, to: SeekFrom) -> Result<u64> {
            self.calls.set(self.calls.get() + 1);
            self.cursor.seek(to)
        }
    }

    fn archive(w: impl Write + Seek) -> zip::result::ZipResult<()> {
        let mut zip = zip::ZipWriter::new(w);
        let options = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Stored);
        for name in ["a.npy", "b.npy"] {
            zip.start_file(name, options)?;
            zip.write_all(&[7u8; 600])?;
        }
        zip.finish()?;
        Ok(())
    }

    /// Out of space half way: the error is the inner writer's, and once it failed the
    /// inner writer gets no further call, the zip writer's drop (which finishes the
    /// archive and prints any failure) included; with room, the archive is the one
    /// written without it.
    #[test]
    fn after_a_failed_write_the_inner_writer_is_left_alone() {
        let calls = Rc::new(Cell::new(0));
        let full = Full { cursor: Cursor::new(Vec::new()), limit: 700, calls: calls.clone() };
        let (err, seen_at_failure) = {
            let mut w = FirstError::new(full).unwrap();
            let mut zip = zip::ZipWriter::new(&mut w);
            let options = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Stored);
            let result = (|| {
                for name in ["a.npy", "b.npy"] {
                    zip.start_file(name, options)?;
                    zip.write_all(&[7u8; 600])?;
                }
                Ok::<_, zip::result::ZipError>(())
            })();
            let seen = calls.get();
            drop(zip);
            (result.unwrap_err(), seen)
        };
        assert!(matches!(&err, zip::result::ZipError::Io(e) if e.kind() == std::io::ErrorKind::StorageFull), "{err:?}");
        assert_eq!(calls.get(), seen_at_failure, "the drop reached the inner writer");
        assert!(seen_at_failure > 0);
        // With room: the same bytes as straight into a cursor.
        let roomy = Full { cursor: Cursor::new(Vec::new()), limit: usize::MAX, calls: Rc::new(Cell::new(0)) };
        let mut wrapped = FirstError::new(roomy).unwrap();
        archive(&mut wrapped).unwrap();
        let mut plain = Cursor::new(Vec::new());
        archive(&mut plain).unwrap();
        assert_eq!(wrapped.into_inner().unwrap().cursor.into_inner(), plain.into_inner());
    }
}

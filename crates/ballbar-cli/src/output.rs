//! Buffered standard output that reports a closed pipe as such.

use std::io::{self, BufWriter, Write};

/// Standard output, buffered.
pub(crate) struct Out {
    inner: BufWriter<io::Stdout>,
}

impl Out {
    pub(crate) fn stdout() -> Out {
        Out { inner: BufWriter::new(io::stdout()) }
    }

    pub(crate) fn flush(&mut self) -> io::Result<()> {
        self.inner.flush()
    }
}

impl Write for Out {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.inner.write(buf)
    }
    fn flush(&mut self) -> io::Result<()> {
        self.inner.flush()
    }
}

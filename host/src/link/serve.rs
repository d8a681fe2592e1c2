//! A simulated board over any `std::io` stream: reads bytes, feeds the handler, writes its
//! replies. Used by the serial (pseudo-terminal) and TCP tests and by `metaprim link serve`.

use std::io::{ErrorKind, Read, Write};
use std::sync::atomic::{AtomicBool, Ordering};

use metaprim_firmware::Handler;

/// Serves `handler` until the stream ends, an I/O error other than a timeout occurs, or `stop`
/// is set (checked whenever a read times out). Announces itself first, as a booting board does.
/// Returns the number of bytes received.
pub fn serve<R: Read, W: Write>(
    handler: &mut Handler<'_>,
    mut rx: R,
    mut tx: W,
    stop: &AtomicBool,
) -> std::io::Result<u64> {
    let mut out = Vec::new();
    handler.announce(&mut |b: &[u8]| out.extend_from_slice(b));
    tx.write_all(&out)?;
    tx.flush()?;
    let mut total = 0u64;
    let mut buf = [0u8; 512];
    while !stop.load(Ordering::Relaxed) {
        let n = match rx.read(&mut buf) {
            Ok(0) => break,
            Ok(n) => n,
            Err(e)
                if matches!(
                    e.kind(),
                    ErrorKind::TimedOut | ErrorKind::WouldBlock | ErrorKind::Interrupted
                ) =>
            {
                continue
            }
            Err(e) => return Err(e),
        };
        total += n as u64;
        out.clear();
        handler.receive(&buf[..n], &mut |b: &[u8]| out.extend_from_slice(b));
        if !out.is_empty() {
            tx.write_all(&out)?;
            tx.flush()?;
        }
    }
    Ok(total)
}

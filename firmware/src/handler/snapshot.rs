//! Snapshot and restore of the handler's learner (format: [`metaprim_core::protocol::snapshot`]):
//! a frozen snapshot is read in chunks; a restore is written in chunks in order and committed
//! with its CRC-32, after which the format, the header and the learner's words are checked.

use metaprim_core::crkr::{storage_len, Crkr};
use metaprim_core::protocol::convert::{
    crkr_error_to_wire as map_crkr, dims_of, position_to_wire, resume_from_wire, to_core_config,
};
use metaprim_core::protocol::frame::CRC32;
use metaprim_core::protocol::{
    snapshot_format, Chunk, Response, SnapshotHeader, WireError, CHUNK_BYTES, SNAPSHOT_FORMAT,
    VERSION,
};

use super::{Handler, Slot};

/// Largest encoded [`SnapshotHeader`] (at 16 state and meta dimensions with a schedule: about
/// 370 bytes).
const HEADER_MAX: usize = 400;

/// A restore in progress.
pub(super) struct Restore {
    total: usize,
    received: usize,
    header_len: usize,
    header: [u8; HEADER_MAX],
}

impl<'a> Handler<'a> {
    /// Encodes the snapshot header into `buf`; returns its length.
    pub(super) fn header(&self, buf: &mut [u8; HEADER_MAX]) -> Result<(usize, usize), WireError> {
        let Slot::Ready(l, c) = &self.slot else {
            return Err(WireError::NotConfigured);
        };
        let h = SnapshotHeader {
            format: SNAPSHOT_FORMAT,
            version: VERSION,
            config: c.clone(),
            len: l.len() as u16,
            rng: self.rng.clone(),
            widths: self.schedule.as_ref().map(position_to_wire),
        };
        let n = postcard::to_slice(&h, &mut buf[..])
            .map_err(|_| WireError::Internal)?
            .len();
        Ok((n, l.raw_storage().len()))
    }

    /// Byte `i` of the snapshot (header of length `hn` in `hbuf`).
    pub(super) fn snapshot_byte(&self, hbuf: &[u8], hn: usize, i: usize) -> u8 {
        if i < 2 {
            return (hn as u16).to_le_bytes()[i];
        }
        let i = i - 2;
        if i < hn {
            return hbuf.get(i).copied().unwrap_or(0);
        }
        let i = i - hn;
        match &self.slot {
            Slot::Ready(l, _) => l
                .raw_storage()
                .get(i / 4)
                .map(|w| w.to_le_bytes()[i % 4])
                .unwrap_or(0),
            Slot::Empty(_) => 0,
        }
    }

    pub(super) fn snapshot_begin(&mut self) -> Result<Response, WireError> {
        let mut hbuf = [0u8; HEADER_MAX];
        let (hn, words) = self.header(&mut hbuf)?;
        let total = 2 + hn + 4 * words;
        let mut d = CRC32.digest();
        d.update(&(hn as u16).to_le_bytes());
        d.update(hbuf.get(..hn).ok_or(WireError::Internal)?);
        if let Slot::Ready(l, _) = &self.slot {
            for w in l.raw_storage() {
                d.update(&w.to_le_bytes());
            }
        }
        let crc = d.finalize();
        let total = u32::try_from(total).map_err(|_| WireError::Internal)?;
        self.snapshot = Some((total, crc));
        Ok(Response::SnapshotInfo {
            total_bytes: total,
            crc,
        })
    }

    pub(super) fn snapshot_chunk(&mut self, offset: u32) -> Result<Response, WireError> {
        let (total, _) = self.snapshot.ok_or(WireError::BadRequest)?;
        if offset > total {
            return Err(WireError::BadRequest);
        }
        let mut hbuf = [0u8; HEADER_MAX];
        let (hn, _) = self.header(&mut hbuf)?;
        let end = (offset as usize + CHUNK_BYTES).min(total as usize);
        let mut bytes = Chunk::new();
        for i in offset as usize..end {
            let _ = bytes.push(self.snapshot_byte(&hbuf, hn, i));
        }
        Ok(Response::Chunk { offset, bytes })
    }

    pub(super) fn restore_begin(&mut self, total: u32) -> Result<Response, WireError> {
        let max_words = storage_len(metaprim_core::crkr::Dims {
            capacity: self.capacity,
            state_dim: self.max_state_dim,
            meta_dim: self.max_meta_dim,
        });
        if (total as usize) < 2 || total as usize > 2 + HEADER_MAX + 4 * max_words {
            return Err(WireError::BadRequest);
        }
        self.discard_learner();
        self.restore = Some(Restore {
            total: total as usize,
            received: 0,
            header_len: 0,
            header: [0; HEADER_MAX],
        });
        Ok(Response::Ok)
    }

    pub(super) fn restore_chunk(
        &mut self,
        offset: u32,
        bytes: &[u8],
    ) -> Result<Response, WireError> {
        let mut r = self.restore.take().ok_or(WireError::BadRequest)?;
        if offset as usize != r.received || r.received + bytes.len() > r.total {
            return Err(WireError::BadRequest); // restore aborted: r dropped
        }
        let Slot::Empty(storage) = &mut self.slot else {
            return Err(WireError::BadRequest);
        };
        for &b in bytes {
            let i = r.received;
            if i < 2 {
                let mut hl = (r.header_len as u16).to_le_bytes();
                hl[i] = b;
                r.header_len = u16::from_le_bytes(hl) as usize;
            } else if i - 2 < r.header_len {
                if r.header_len > HEADER_MAX {
                    return Err(WireError::BadRequest);
                }
                r.header[i - 2] = b;
            } else {
                let j = i - 2 - r.header_len;
                let Some(w) = storage.get_mut(j / 4) else {
                    return Err(WireError::BadRequest);
                };
                let mut wb = w.to_le_bytes();
                wb[j % 4] = b;
                *w = f32::from_le_bytes(wb);
            }
            r.received += 1;
        }
        self.restore = Some(r);
        Ok(Response::Ok)
    }

    pub(super) fn restore_commit(&mut self, crc: u32) -> Result<Response, WireError> {
        let r = self.restore.take().ok_or(WireError::BadRequest)?;
        if r.received != r.total || r.header_len > HEADER_MAX || r.total < 2 + r.header_len {
            return Err(WireError::BadRequest);
        }
        // The CRC first (over the bytes as received, whatever they say), then the format, then
        // the header: a foreign snapshot is named as such, never misread.
        let body = r.total - 2 - r.header_len;
        let mut d = CRC32.digest();
        d.update(&(r.header_len as u16).to_le_bytes());
        d.update(&r.header[..r.header_len]);
        if let Slot::Empty(storage) = &self.slot {
            for (k, w) in storage.iter().take(body.div_ceil(4)).enumerate() {
                let b = w.to_le_bytes();
                d.update(&b[..(body - 4 * k).min(4)]);
            }
        }
        if d.finalize() != crc {
            return Err(WireError::CrcMismatch);
        }
        let mut prefix = [0u8; 2 + HEADER_MAX];
        prefix[..2].copy_from_slice(&(r.header_len as u16).to_le_bytes());
        prefix[2..2 + r.header_len].copy_from_slice(&r.header[..r.header_len]);
        let (format, version) =
            snapshot_format(&prefix[..2 + r.header_len]).ok_or(WireError::Undecodable)?;
        if format != SNAPSHOT_FORMAT || version != VERSION {
            return Err(WireError::IncompatibleSnapshot { format, version });
        }
        let header: SnapshotHeader =
            postcard::from_bytes(&r.header[..r.header_len]).map_err(|_| WireError::Undecodable)?;
        self.check_config_dims(&header.config)?;
        let mut cfg = to_core_config(&header.config)?;
        let mut schedule = self.schedule_of(&header.config)?;
        match (&mut schedule, &header.widths) {
            (Some(s), Some(p)) => resume_from_wire(s, p)?,
            (None, None) => {}
            _ => return Err(WireError::BadRequest),
        }
        // The words were factorised with the widths the schedule chose last.
        if let Some(h) = schedule.as_ref().and_then(|s| s.chosen()) {
            cfg.bandwidths.iter_mut().zip(h).for_each(|(o, &v)| *o = v);
        }
        let dims = dims_of(&header.config);
        let dg = dims.meta_dim;
        if body != 4 * storage_len(dims) {
            return Err(WireError::BadRequest);
        }
        let storage = self.take_storage();
        match Crkr::from_raw(storage, dims, header.len as usize, cfg) {
            Ok(l) => {
                let len = l.len() as u16;
                if self.limits.is_some_and(|(n, _)| n != dg) {
                    self.limits = None;
                }
                self.rng = header.rng;
                self.slot = Slot::Ready(l, header.config);
                self.schedule = schedule;
                Ok(Response::Restored { len })
            }
            Err((e, storage)) => {
                self.slot = Slot::Empty(storage);
                Err(map_crkr(e))
            }
        }
    }
}

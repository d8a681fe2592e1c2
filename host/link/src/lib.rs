//! # The link to a board
//!
//! One byte transport everywhere: the no_std `embedded-io` 0.7 [`Read`](embedded_io::Read) and
//! [`Write`](embedded_io::Write) traits (with `std::io::Error` as the host's error type), so a
//! board HAL's UART and the host's ports are interchangeable. Layers, bottom up:
//! - transports: [`Loopback`] (the firmware's [`Handler`](metaprim_firmware::Handler) linked into
//!   the host), [`SerialLink`] (`serialport`, any baud rate), [`TcpLink`] (`std::net`, nodelay;
//!   QEMU's emulated UART), and [`Faulty`], a wrapper that drops, duplicates, truncates and
//!   bit-flips frames at a seeded rate in both directions;
//! - [`qemu`]: the firmware image booted under `qemu-system-arm` (mps2-an386), its UART0 on a
//!   local TCP socket: process management, port, waiting for the board's announce frame;
//! - [`Client`]: requests with sequence numbers, a timeout and retries, typed errors;
//! - [`serve`](mod@serve): a simulated board that serves a handler over any `std::io` stream
//!   (tests), and [`serve_tcp`], `metaprim link serve`: one session at a time, idle and write
//!   timeouts, a shared token (see its module docs and README "Security of `link serve`").
//!
//! Transports' `read` returns `Err(TimedOut)` when nothing arrives within their poll interval
//! (at once for the loopback, where nothing can arrive later); the client owns the deadline.

pub mod client;
pub mod faults;
pub mod loopback;
pub mod qemu;
pub mod serial;
pub mod serve;
pub mod tcp;

pub use client::{
    env_token, parse_token, Client, ClientConfig, ClientError, LinkStats, Rto, TOKEN_ENV,
};
pub use faults::{FaultCounts, Faulty};
pub use loopback::Loopback;
pub use serial::SerialLink;
pub use serve::{check_listen, serve, serve_tcp, ServeConfig};
pub use tcp::TcpLink;

use std::time::Duration;

/// A byte transport with the host's error type: what the client runs over.
pub trait Transport:
    embedded_io::Read<Error = std::io::Error> + embedded_io::Write<Error = std::io::Error> + Send
{
}

impl<T> Transport for T where
    T: embedded_io::Read<Error = std::io::Error>
        + embedded_io::Write<Error = std::io::Error>
        + Send
{
}

/// Where the board is, as given on the command line (`--via`).
#[derive(Clone, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum Via {
    /// The firmware handler in-process.
    Loopback,
    /// A serial port: `serial:PATH[@BAUD]` (default 115200 baud).
    Serial {
        /// Device path.
        path: String,
        /// Baud rate.
        baud: u32,
    },
    /// A TCP socket: `tcp:HOST:PORT`.
    Tcp {
        /// `HOST:PORT`.
        addr: String,
    },
    /// The firmware image booted under QEMU (built first if needed; [`qemu::QemuBoard`]):
    /// `qemu` is the mps2-an386, `qemu:MACHINE` names the board ([`qemu::Machine`]).
    Qemu(qemu::Machine),
}

impl std::str::FromStr for Via {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        if s == "loopback" {
            return Ok(Via::Loopback);
        }
        if s == "qemu" {
            return Ok(Via::Qemu(qemu::Machine::default()));
        }
        if let Some(m) = s.strip_prefix("qemu:") {
            return m
                .parse()
                .map(Via::Qemu)
                .map_err(|e| format!("{e} in --via {s} (want qemu or qemu:MACHINE)"));
        }
        if let Some(rest) = s.strip_prefix("serial:") {
            let (path, baud) = match rest.rsplit_once('@') {
                Some((p, b)) => {
                    let baud = b.parse::<u32>().ok().filter(|&b| b > 0).ok_or_else(|| {
                        format!("bad baud rate '{b}' in --via {s} (want serial:PATH[@BAUD])")
                    })?;
                    (p, baud)
                }
                None => (rest, 115_200),
            };
            if path.is_empty() {
                return Err(format!("empty serial path in --via {s}"));
            }
            return Ok(Via::Serial {
                path: path.to_string(),
                baud,
            });
        }
        if let Some(addr) = s.strip_prefix("tcp:") {
            if addr
                .rsplit_once(':')
                .is_none_or(|(h, p)| h.is_empty() || p.parse::<u16>().is_err())
            {
                return Err(format!("bad address in --via {s} (want tcp:HOST:PORT)"));
            }
            return Ok(Via::Tcp {
                addr: addr.to_string(),
            });
        }
        Err(format!(
            "unknown --via '{s}' (want loopback, serial:PATH[@BAUD], tcp:HOST:PORT, qemu or qemu:MACHINE)"
        ))
    }
}

/// The board configuration a loopback simulates: the real board's (issue 5): capacity 128,
/// state dims up to 6, meta dims up to 15.
pub const BOARD_CAPACITY: usize = 128;
/// Largest state dimension of the simulated board.
pub const BOARD_STATE_DIM: usize = 6;
/// Largest meta-parameter dimension of the simulated board.
pub const BOARD_META_DIM: usize = 15;

/// Opens a transport. A loopback gets a board with the given capacity (at least
/// [`BOARD_CAPACITY`]) and the board's dimensions, seeded with `seed`. `qemu` builds the firmware
/// image if needed and boots it (QEMU is killed when the transport is dropped).
pub fn open(via: &Via, loopback_capacity: usize, seed: u64) -> Result<Box<dyn Transport>, String> {
    match via {
        Via::Loopback => Ok(Box::new(
            Loopback::board(
                loopback_capacity.max(BOARD_CAPACITY),
                BOARD_STATE_DIM,
                BOARD_META_DIM,
                seed,
            )
            .map_err(|e| format!("loopback board: {e}"))?,
        )),
        Via::Qemu(machine) => {
            let build = qemu::BuildOptions {
                machine: *machine,
                ..qemu::BuildOptions::default()
            };
            let image = qemu::build_image(&build).map_err(|e| e.to_string())?;
            let board = qemu::QemuBoard::boot(&qemu::QemuOptions::for_machine(*machine, image))
                .map_err(|e| e.to_string())?;
            board
                .set_read_timeout(Some(Duration::from_millis(20)))
                .map_err(|e| e.to_string())?;
            Ok(Box::new(Polled(board)))
        }
        Via::Serial { path, baud } => Ok(Box::new(
            SerialLink::open(path, *baud, Duration::from_millis(20))
                .map_err(|e| format!("cannot open serial port {path}: {e}"))?,
        )),
        // A 1 ms poll: the client's adapted timeout can be a few milliseconds over TCP, and a
        // read returns at once when a reply is there (the poll only paces the wait for a lost
        // one).
        Via::Tcp { addr } => Ok(Box::new(
            TcpLink::connect(addr, Duration::from_millis(1))
                .map_err(|e| format!("cannot connect to {addr}: {e}"))?,
        )),
    }
}

/// A `std::io` stream whose read timeout (`WouldBlock` on Unix sockets) shows as `TimedOut`,
/// as the client expects of a transport: used for the QEMU board's UART socket.
pub struct Polled<T>(pub T);

impl<T> embedded_io::ErrorType for Polled<T> {
    type Error = std::io::Error;
}

impl<T: std::io::Read> embedded_io::Read for Polled<T> {
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, std::io::Error> {
        match self.0.read(buf) {
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                Err(std::io::Error::from(std::io::ErrorKind::TimedOut))
            }
            r => r,
        }
    }
}

impl<T: std::io::Write> embedded_io::Write for Polled<T> {
    fn write(&mut self, buf: &[u8]) -> Result<usize, std::io::Error> {
        self.0.write(buf)
    }
    fn flush(&mut self) -> Result<(), std::io::Error> {
        self.0.flush()
    }
}

/// The client settings that suit a transport: the loopback answers synchronously, so a missing
/// reply is known lost at once (timeout 0); a port or socket waits `timeout`.
pub fn client_config(via: &Via, timeout: Duration) -> ClientConfig {
    match via {
        Via::Loopback => ClientConfig {
            timeout: Duration::ZERO,
            ..ClientConfig::default()
        },
        _ => ClientConfig {
            timeout,
            ..ClientConfig::default()
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn via_parses() {
        assert_eq!("loopback".parse::<Via>(), Ok(Via::Loopback));
        assert_eq!(
            "qemu".parse::<Via>(),
            Ok(Via::Qemu(qemu::Machine::Mps2An386))
        );
        assert_eq!(
            "qemu:netduinoplus2".parse::<Via>(),
            Ok(Via::Qemu(qemu::Machine::NetduinoPlus2))
        );
        assert_eq!(
            "qemu:mps2-an386".parse::<Via>(),
            Ok(Via::Qemu(qemu::Machine::Mps2An386))
        );
        assert_eq!(
            "serial:/dev/ttyUSB0@921600".parse::<Via>(),
            Ok(Via::Serial {
                path: "/dev/ttyUSB0".into(),
                baud: 921_600
            })
        );
        assert_eq!(
            "serial:/dev/pts/3".parse::<Via>(),
            Ok(Via::Serial {
                path: "/dev/pts/3".into(),
                baud: 115_200
            })
        );
        assert_eq!(
            "tcp:127.0.0.1:5555".parse::<Via>(),
            Ok(Via::Tcp {
                addr: "127.0.0.1:5555".into()
            })
        );
        for bad in [
            "",
            "qemu?",
            "qemu:",
            "qemu:netduino3",
            "nonsense",
            "serial:",
            "serial:/dev/x@0",
            "serial:/dev/x@fast",
            "tcp:host",
            "tcp::1",
        ] {
            assert!(bad.parse::<Via>().is_err(), "{bad}");
        }
    }
}

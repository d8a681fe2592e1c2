//! The firmware image booted under QEMU, its UART on a TCP socket: process management, the port,
//! and waiting for the board's announce frame. Two boards ([`Machine`]): `mps2-an386` (the
//! default, UART0) and `netduinoplus2` (STM32F405, USART1); both images come from one build of
//! the firmware package.
//!
//! The host listens first (port 0, so no fixed port and no race), then starts QEMU with
//! `-serial tcp:127.0.0.1:PORT,nodelay=on` (without `nodelay` a round trip takes ~48 ms instead of
//! ~1 ms), accepts its connection and waits for the frame the firmware sends unprompted after
//! boot. [`QemuBoard`] is then an `embedded-io` 0.7 byte transport like any other; dropping it
//! kills QEMU. Semihosting output of the image (QEMU's stdout) is collected for
//! [`QemuBoard::semihosting_output`].

use std::fmt;
use std::io::{self, Read as _, Write as _};
use std::net::{TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::{Arc, Mutex};
use std::thread;
use std::time::{Duration, Instant};

/// The QEMU program the link starts.
pub const QEMU_PROGRAM: &str = "qemu-system-arm";

/// The rustc target of the image.
pub const FIRMWARE_TARGET: &str = "thumbv7em-none-eabihf";

/// The firmware package (its mps2-an386 binary has the same name).
pub const FIRMWARE_PACKAGE: &str = "metaprim-firmware";

/// The emulated boards the firmware has an image for (QEMU 7.2 and later have both machines).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Machine {
    /// `mps2-an386`: ARM MPS2 with the AN386 Cortex-M4 image, CMSDK UART0, 25 MHz.
    #[default]
    Mps2An386,
    /// `netduinoplus2`: Netduino Plus 2, STM32F405 (Cortex-M4F), USART1 through `stm32f4xx-hal`,
    /// 168 MHz.
    NetduinoPlus2,
}

impl Machine {
    /// Every machine, the default first.
    pub const ALL: [Machine; 2] = [Machine::Mps2An386, Machine::NetduinoPlus2];

    /// QEMU's name of the machine (`-machine NAME`).
    pub fn qemu_name(self) -> &'static str {
        match self {
            Machine::Mps2An386 => "mps2-an386",
            Machine::NetduinoPlus2 => "netduinoplus2",
        }
    }

    /// The firmware binary built for it.
    pub fn binary(self) -> &'static str {
        match self {
            Machine::Mps2An386 => FIRMWARE_PACKAGE,
            Machine::NetduinoPlus2 => "metaprim-firmware-netduino",
        }
    }

    /// The board and the UART its first `-serial` is, for messages.
    pub fn describe(self) -> &'static str {
        match self {
            Machine::Mps2An386 => "QEMU mps2-an386 (Cortex-M4F), UART0",
            Machine::NetduinoPlus2 => "QEMU netduinoplus2 (STM32F405, Cortex-M4F), USART1",
        }
    }
}

impl fmt::Display for Machine {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.qemu_name())
    }
}

impl std::str::FromStr for Machine {
    type Err = String;

    /// QEMU's names, or the short `mps2` / `netduino`.
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "mps2-an386" | "mps2" => Ok(Machine::Mps2An386),
            "netduinoplus2" | "netduino" => Ok(Machine::NetduinoPlus2),
            _ => Err(format!(
                "unknown QEMU machine '{s}' (want mps2-an386 or netduinoplus2)"
            )),
        }
    }
}

/// Largest announce frame accepted while booting, in bytes.
const MAX_ANNOUNCE: usize = 4096;

/// What went wrong starting or talking to the emulated board.
#[derive(Debug)]
#[non_exhaustive]
pub enum QemuError {
    /// `qemu-system-arm` could not be started (missing?).
    Spawn(io::Error),
    /// Building the image failed; the text is cargo's message.
    Build(String),
    /// Socket or pipe I/O failed.
    Io(io::Error),
    /// A wait ran out: what was awaited.
    Timeout(&'static str),
    /// QEMU exited early; its status and standard error.
    Exited(ExitStatus, String),
    /// The board's first frame was longer than `MAX_ANNOUNCE` bytes without a delimiter.
    BadAnnounce,
}

impl fmt::Display for QemuError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Spawn(e) => write!(
                f,
                "cannot start {QEMU_PROGRAM}: {e} (install it: apt-get install qemu-system-arm)"
            ),
            Self::Build(m) => write!(f, "building the firmware image failed: {m}"),
            Self::Io(e) => write!(f, "QEMU link I/O: {e}"),
            Self::Timeout(what) => write!(f, "timed out waiting for {what}"),
            Self::Exited(s, err) => write!(f, "QEMU exited early ({s}): {}", err.trim()),
            Self::BadAnnounce => write!(
                f,
                "the board's announce frame has no delimiter within {MAX_ANNOUNCE} bytes"
            ),
        }
    }
}

impl std::error::Error for QemuError {}

impl From<io::Error> for QemuError {
    fn from(e: io::Error) -> Self {
        Self::Io(e)
    }
}

/// Whether `qemu-system-arm` can be run here.
pub fn qemu_available() -> bool {
    Command::new(QEMU_PROGRAM)
        .arg("--version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .map(|s| s.success())
        .unwrap_or(false)
}

/// The workspace this host binary was built from (the image is built there): two levels above
/// this crate's manifest (`host/link/`).
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .ancestors()
        .nth(2)
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("."))
}

/// How to build the image.
#[derive(Clone, Debug, Default)]
pub struct BuildOptions {
    /// Cargo features of the firmware (e.g. `["diag"]` for the measurement image).
    pub features: Vec<String>,
    /// Target directory; `None`: `$CARGO_TARGET_DIR` or the workspace's `target/` (the `diag`
    /// image should get its own, so that it does not overwrite the plain image).
    pub target_dir: Option<PathBuf>,
    /// The board whose image's path is returned (the build makes both).
    pub machine: Machine,
}

/// Builds the images with `cargo build --release -p metaprim-firmware --target
/// thumbv7em-none-eabihf` (cargo skips the work when it is up to date) and returns the ELF's path
/// for `opts.machine`.
pub fn build_image(opts: &BuildOptions) -> Result<PathBuf, QemuError> {
    let root = workspace_root();
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let target_dir = match &opts.target_dir {
        Some(d) => d.clone(),
        None => std::env::var_os("CARGO_TARGET_DIR")
            .map(PathBuf::from)
            .unwrap_or_else(|| root.join("target")),
    };
    let mut cmd = Command::new(cargo);
    cmd.current_dir(&root)
        .args([
            "build",
            "--release",
            "-p",
            FIRMWARE_PACKAGE,
            "--target",
            FIRMWARE_TARGET,
        ])
        .arg("--target-dir")
        .arg(&target_dir)
        .stdin(Stdio::null());
    if !opts.features.is_empty() {
        cmd.arg("--features").arg(opts.features.join(","));
    }
    let out = cmd
        .output()
        .map_err(|e| QemuError::Build(format!("cannot run cargo: {e}")))?;
    if !out.status.success() {
        let err = String::from_utf8_lossy(&out.stderr);
        let tail: Vec<&str> = err.lines().rev().take(30).collect();
        let tail: Vec<&str> = tail.into_iter().rev().collect();
        let mut msg = tail.join("\n");
        if err.contains("target may not be installed") {
            msg.push_str("\n(install the target: rustup target add thumbv7em-none-eabihf)");
        }
        return Err(QemuError::Build(msg));
    }
    Ok(target_dir
        .join(FIRMWARE_TARGET)
        .join("release")
        .join(opts.machine.binary()))
}

/// How to boot the image.
#[derive(Clone, Debug)]
pub struct QemuOptions {
    /// The board to emulate (the image must be built for it).
    pub machine: Machine,
    /// The ELF image.
    pub image: PathBuf,
    /// Extra QEMU arguments, e.g. `["-icount", "shift=0"]` for repeatable instruction counts.
    pub extra_args: Vec<String>,
    /// Longest wait for QEMU to connect and the board to announce itself.
    pub boot_timeout: Duration,
    /// Read timeout of the socket afterwards (`None`: block).
    pub read_timeout: Option<Duration>,
}

impl QemuOptions {
    /// Defaults for `image` on the mps2-an386: no extra arguments, 20 s to boot, 10 s read
    /// timeout.
    pub fn new(image: impl Into<PathBuf>) -> Self {
        Self::for_machine(Machine::default(), image)
    }

    /// Defaults for `image` on `machine`.
    pub fn for_machine(machine: Machine, image: impl Into<PathBuf>) -> Self {
        Self {
            machine,
            image: image.into(),
            extra_args: Vec::new(),
            boot_timeout: Duration::from_secs(20),
            read_timeout: Some(Duration::from_secs(10)),
        }
    }

    /// The full QEMU command line for a host listening on `port`.
    pub fn command_args(&self, port: u16) -> Vec<String> {
        let mut args: Vec<String> = [
            "-machine",
            self.machine.qemu_name(),
            "-nographic",
            "-monitor",
            "none",
            "-semihosting-config",
            "enable=on,target=native",
            "-kernel",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        args.push(self.image.display().to_string());
        args.push("-serial".into());
        args.push(format!("tcp:127.0.0.1:{port},nodelay=on"));
        args.extend(self.extra_args.iter().cloned());
        args
    }
}

/// A booted emulated board: the QEMU process and the socket carrying its UART0. Reads and writes
/// go to the board (`embedded-io` 0.7 and `std::io`); dropping it kills QEMU.
pub struct QemuBoard {
    child: Child,
    stream: TcpStream,
    port: u16,
    announce: Vec<u8>,
    stdout: Arc<Mutex<String>>,
    stderr: Arc<Mutex<String>>,
}

fn collect(mut pipe: impl io::Read + Send + 'static, into: Arc<Mutex<String>>) {
    thread::spawn(move || {
        let mut buf = [0u8; 4096];
        while let Ok(n) = pipe.read(&mut buf) {
            if n == 0 {
                break;
            }
            if let Ok(mut s) = into.lock() {
                s.push_str(&String::from_utf8_lossy(&buf[..n]));
            }
        }
    });
}

impl QemuBoard {
    /// Boots the image: listens on 127.0.0.1 port 0, starts QEMU, accepts its connection and waits
    /// for the board's first frame (bytes up to and including the 0x00 delimiter), all within
    /// `opts.boot_timeout`.
    pub fn boot(opts: &QemuOptions) -> Result<Self, QemuError> {
        let deadline = Instant::now() + opts.boot_timeout;
        let listener = TcpListener::bind("127.0.0.1:0")?;
        let port = listener.local_addr()?.port();
        let mut child = Command::new(QEMU_PROGRAM)
            .args(opts.command_args(port))
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(QemuError::Spawn)?;
        let stdout = Arc::new(Mutex::new(String::new()));
        let stderr = Arc::new(Mutex::new(String::new()));
        if let Some(p) = child.stdout.take() {
            collect(p, stdout.clone());
        }
        if let Some(p) = child.stderr.take() {
            collect(p, stderr.clone());
        }
        // From here on, `board` owns the child: an early return kills it.
        let accepted = Self::accept(&listener, &mut child, &stderr, deadline);
        let stream = match accepted {
            Ok(s) => s,
            Err(e) => {
                let _ = child.kill();
                let _ = child.wait();
                return Err(e);
            }
        };
        let mut board = Self {
            child,
            stream,
            port,
            announce: Vec::new(),
            stdout,
            stderr,
        };
        board.announce = board.read_announce(deadline)?;
        board.stream.set_read_timeout(opts.read_timeout)?;
        Ok(board)
    }

    fn accept(
        listener: &TcpListener,
        child: &mut Child,
        stderr: &Arc<Mutex<String>>,
        deadline: Instant,
    ) -> Result<TcpStream, QemuError> {
        listener.set_nonblocking(true)?;
        loop {
            match listener.accept() {
                Ok((s, _)) => {
                    s.set_nonblocking(false)?;
                    s.set_nodelay(true)?;
                    return Ok(s);
                }
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => {}
                Err(e) => return Err(e.into()),
            }
            if let Some(status) = child.try_wait()? {
                thread::sleep(Duration::from_millis(50));
                let err = stderr.lock().map(|s| s.clone()).unwrap_or_default();
                return Err(QemuError::Exited(status, err));
            }
            if Instant::now() >= deadline {
                return Err(QemuError::Timeout("QEMU to connect to the UART socket"));
            }
            thread::sleep(Duration::from_millis(5));
        }
    }

    fn read_announce(&mut self, deadline: Instant) -> Result<Vec<u8>, QemuError> {
        let mut frame = Vec::new();
        let mut byte = [0u8; 1];
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Err(QemuError::Timeout("the board's announce frame"));
            }
            self.stream.set_read_timeout(Some(left))?;
            match self.stream.read(&mut byte) {
                Ok(0) => return Err(self.exited_error()),
                Ok(_) => {
                    frame.push(byte[0]);
                    if byte[0] == 0 {
                        return Ok(frame);
                    }
                    if frame.len() > MAX_ANNOUNCE {
                        return Err(QemuError::BadAnnounce);
                    }
                }
                Err(e)
                    if matches!(
                        e.kind(),
                        io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut
                    ) => {}
                Err(e) => return Err(e.into()),
            }
        }
    }

    fn exited_error(&mut self) -> QemuError {
        thread::sleep(Duration::from_millis(50));
        match self.child.try_wait() {
            Ok(Some(status)) => QemuError::Exited(status, self.stderr_output()),
            _ => QemuError::Io(io::Error::new(
                io::ErrorKind::UnexpectedEof,
                "the board closed the UART socket",
            )),
        }
    }

    /// The frame the board sent after boot, with its 0x00 delimiter.
    pub fn announce(&self) -> &[u8] {
        &self.announce
    }

    /// The local TCP port QEMU's UART connected to.
    pub fn port(&self) -> u16 {
        self.port
    }

    /// The socket to the board's UART (e.g. to change its timeouts).
    pub fn stream(&self) -> &TcpStream {
        &self.stream
    }

    /// Sets the socket's read timeout (`None`: block).
    pub fn set_read_timeout(&self, t: Option<Duration>) -> Result<(), QemuError> {
        Ok(self.stream.set_read_timeout(t)?)
    }

    /// Everything the image printed over semihosting (QEMU's standard output) so far.
    pub fn semihosting_output(&self) -> String {
        self.stdout.lock().map(|s| s.clone()).unwrap_or_default()
    }

    /// QEMU's standard error so far.
    pub fn stderr_output(&self) -> String {
        self.stderr.lock().map(|s| s.clone()).unwrap_or_default()
    }

    /// Whether QEMU has exited, and how (e.g. a firmware panic exits with status 1 over
    /// semihosting).
    pub fn try_exit_status(&mut self) -> Result<Option<ExitStatus>, QemuError> {
        Ok(self.child.try_wait()?)
    }

    /// Kills QEMU now (a board reset or power loss, as far as the host can tell).
    pub fn kill(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }

    /// Stops QEMU politely (SIGTERM, so it flushes the semihosting output still buffered in its
    /// stdout), killing it after 2 s, and returns everything the image printed.
    pub fn shutdown(&mut self) -> String {
        if let Ok(None) = self.child.try_wait() {
            if let Ok(pid) = i32::try_from(self.child.id()) {
                // SAFETY: signalling our own child process, which has not been reaped yet.
                unsafe { libc::kill(pid, libc::SIGTERM) };
            }
            let deadline = Instant::now() + Duration::from_secs(2);
            while matches!(self.child.try_wait(), Ok(None)) && Instant::now() < deadline {
                thread::sleep(Duration::from_millis(10));
            }
        }
        self.kill();
        // Let the pipe reader threads take the last bytes.
        thread::sleep(Duration::from_millis(50));
        self.semihosting_output()
    }
}

impl Drop for QemuBoard {
    fn drop(&mut self) {
        self.kill();
    }
}

impl io::Read for QemuBoard {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        self.stream.read(buf)
    }
}

impl io::Write for QemuBoard {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.stream.write(buf)
    }
    fn flush(&mut self) -> io::Result<()> {
        self.stream.flush()
    }
}

impl embedded_io::ErrorType for QemuBoard {
    type Error = io::Error;
}

impl embedded_io::Read for QemuBoard {
    /// As [`TcpLink`](super::TcpLink): nothing within the socket's read timeout is
    /// `Err(TimedOut)`, which the [`Client`](super::Client) treats as "no reply yet".
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, Self::Error> {
        match self.stream.read(buf) {
            Err(e) if e.kind() == io::ErrorKind::WouldBlock => {
                Err(io::Error::from(io::ErrorKind::TimedOut))
            }
            r => r,
        }
    }
}

impl embedded_io::Write for QemuBoard {
    fn write(&mut self, buf: &[u8]) -> Result<usize, Self::Error> {
        self.stream.write(buf)
    }
    fn flush(&mut self) -> Result<(), Self::Error> {
        self.stream.flush()
    }
}

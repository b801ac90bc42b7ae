//! A pseudo-terminal pair standing in for the serial cable: the simulator holds
//! the master end, a client opens the slave end by its path like a real port.

use std::io;
use std::os::fd::{AsRawFd, OwnedFd};
use std::path::PathBuf;
use std::pin::Pin;
use std::task::{ready, Context, Poll};

use nix::fcntl::{fcntl, FcntlArg, OFlag};
use nix::sys::termios::{self, SetArg};
use tokio::io::unix::AsyncFd;
use tokio::io::{AsyncRead, AsyncWrite, ReadBuf};

/// The master end of a pseudo-terminal, with the slave kept open.
///
/// Keeping a slave descriptor open means the master never reads EIO while no
/// client has the port open, so clients can come and go like on a real cable;
/// it also lets the simulator read the rate a client set on the port.
pub struct PtyMaster {
    master: AsyncFd<OwnedFd>,
    slave: OwnedFd,
    path: PathBuf,
}

impl PtyMaster {
    /// Opens a new pair; the slave starts in raw mode, so nothing is echoed or
    /// translated before a client sets it up.
    pub fn open() -> io::Result<PtyMaster> {
        let pair = nix::pty::openpty(None, None).map_err(io::Error::from)?;
        let mut t = termios::tcgetattr(&pair.slave).map_err(io::Error::from)?;
        termios::cfmakeraw(&mut t);
        termios::tcsetattr(&pair.slave, SetArg::TCSANOW, &t).map_err(io::Error::from)?;
        let path = nix::unistd::ttyname(&pair.slave).map_err(io::Error::from)?;
        let flags = fcntl(pair.master.as_raw_fd(), FcntlArg::F_GETFL).map_err(io::Error::from)?;
        let flags = OFlag::from_bits_truncate(flags) | OFlag::O_NONBLOCK;
        fcntl(pair.master.as_raw_fd(), FcntlArg::F_SETFL(flags)).map_err(io::Error::from)?;
        // SAFETY: the OwnedFd is moved into the AsyncFd, which owns it until
        // it is dropped; its descriptor stays open and the same all that time.
        let master = unsafe { AsyncFd::register(pair.master) }.map_err(|e| e.into_parts().1)?;
        Ok(PtyMaster {
            master,
            slave: pair.slave,
            path,
        })
    }

    /// The slave's device path, for the client.
    pub fn path(&self) -> &std::path::Path {
        &self.path
    }

    /// A second handle on the slave end that reads the rate a client set.
    pub fn baud_probe(&self) -> io::Result<BaudProbe> {
        Ok(BaudProbe {
            slave: self.slave.try_clone()?,
        })
    }
}

/// Reads the serial rate a client set on a pseudo-terminal's slave end.
pub struct BaudProbe {
    slave: OwnedFd,
}

impl BaudProbe {
    /// The rate the client set on its end (a pseudo-terminal keeps it but
    /// ignores it; a simulator uses it to behave like a real line).
    pub fn client_baud(&self) -> Option<u32> {
        // TCGETS2 gives the rate as a number however it was set (a B-constant
        // or BOTHER, as serialport does); the classic getters only know the constants.
        // SAFETY: a zeroed termios2 is a valid value for the kernel to fill.
        let mut t: nix::libc::termios2 = unsafe { std::mem::zeroed() };
        // SAFETY: TCGETS2 writes one termios2 for the terminal descriptor we own.
        let r = unsafe { nix::libc::ioctl(self.slave.as_raw_fd(), nix::libc::TCGETS2, &mut t) };
        (r == 0 && t.c_ispeed > 0).then_some(t.c_ispeed)
    }
}

impl AsyncRead for PtyMaster {
    fn poll_read(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &mut ReadBuf<'_>,
    ) -> Poll<io::Result<()>> {
        loop {
            let mut guard = ready!(self.master.poll_read_ready(cx))?;
            let unfilled = buf.initialize_unfilled();
            match guard
                .try_io(|fd| nix::unistd::read(fd.as_raw_fd(), unfilled).map_err(io::Error::from))
            {
                Ok(Ok(n)) => {
                    buf.advance(n);
                    return Poll::Ready(Ok(()));
                }
                Ok(Err(e)) => return Poll::Ready(Err(e)),
                Err(_would_block) => continue,
            }
        }
    }
}

impl AsyncWrite for PtyMaster {
    fn poll_write(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &[u8],
    ) -> Poll<io::Result<usize>> {
        loop {
            let mut guard = ready!(self.master.poll_write_ready(cx))?;
            match guard.try_io(|fd| nix::unistd::write(fd.get_ref(), buf).map_err(io::Error::from))
            {
                Ok(r) => return Poll::Ready(r),
                Err(_would_block) => continue,
            }
        }
    }

    fn poll_flush(self: Pin<&mut Self>, _cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        Poll::Ready(Ok(()))
    }

    fn poll_shutdown(self: Pin<&mut Self>, _cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        Poll::Ready(Ok(()))
    }
}

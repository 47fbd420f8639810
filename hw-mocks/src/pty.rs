//! A simulated device's pseudo-terminal, published under a stable path.
//!
//! The host opens the path exactly as it opens `/dev/kobuki` (it is a symlink to the slave,
//! `/dev/pts/N`); the device side is the master. Both ends are raw (no echo, no line buffering,
//! no CR/LF translation) at 115200 baud. Unplugging removes the symlink and closes the pair, so the
//! host's reads fail (EIO) and its path is gone; plugging back in makes a new pair behind the
//! same path.
//!
//! The device keeps the slave open itself, for two reasons: the master then never reads EIO
//! while the host has the port closed, and `FIONREAD` on the slave tells how many written bytes
//! the host has not read yet (the lockstep waits on that). serialport's `TIOCEXCL` on the host's
//! open does not affect this descriptor, which was opened first, and serialport clears it on close.

use std::ffi::CStr;
use std::io;
use std::os::fd::{AsRawFd, FromRawFd, OwnedFd, RawFd};
use std::os::unix::ffi::OsStrExt;
use std::path::{Path, PathBuf};

/// The line rate the simulated devices talk at (both Kobuki and StarGazer defaults).
pub const LINK_BAUD: u32 = 115_200;

/// One pseudo-terminal pair with its published path.
#[derive(Debug)]
pub(crate) struct Pty {
    master: OwnedFd,
    slave: OwnedFd,
    slave_name: PathBuf,
    link: PathBuf,
}

fn check(ret: libc::c_int) -> io::Result<libc::c_int> {
    if ret < 0 {
        Err(io::Error::last_os_error())
    } else {
        Ok(ret)
    }
}

fn set_raw(fd: RawFd) -> io::Result<()> {
    // SAFETY: termios is plain data; tcgetattr fills it for a valid tty descriptor.
    let mut t: libc::termios = unsafe { core::mem::zeroed() };
    check(unsafe { libc::tcgetattr(fd, &mut t) })?;
    // SAFETY: t is a valid termios.
    unsafe { libc::cfmakeraw(&mut t) };
    t.c_cflag |= libc::CREAD | libc::CLOCAL;
    check(unsafe { libc::cfsetspeed(&mut t, libc::B115200) })?;
    // SAFETY: fd is a tty, t a valid termios.
    check(unsafe { libc::tcsetattr(fd, libc::TCSANOW, &t) })?;
    Ok(())
}

fn set_cloexec_nonblock(fd: RawFd, nonblock: bool) -> io::Result<()> {
    // SAFETY: fcntl on a descriptor we own.
    let fdflags = check(unsafe { libc::fcntl(fd, libc::F_GETFD) })?;
    check(unsafe { libc::fcntl(fd, libc::F_SETFD, fdflags | libc::FD_CLOEXEC) })?;
    if nonblock {
        let fl = check(unsafe { libc::fcntl(fd, libc::F_GETFL) })?;
        check(unsafe { libc::fcntl(fd, libc::F_SETFL, fl | libc::O_NONBLOCK) })?;
    }
    Ok(())
}

impl Pty {
    /// Creates a raw pair and publishes its slave at `link` (a symlink, replacing an older
    /// symlink there; anything else at that path is refused).
    pub(crate) fn open(link: &Path) -> io::Result<Pty> {
        let (mut m, mut s): (libc::c_int, libc::c_int) = (-1, -1);
        // SAFETY: openpty writes two descriptors; the name, termios and winsize are optional.
        check(unsafe {
            libc::openpty(
                &mut m,
                &mut s,
                core::ptr::null_mut(),
                core::ptr::null(),
                core::ptr::null(),
            )
        })?;
        // SAFETY: openpty succeeded, so both descriptors are open and ours.
        let (master, slave) = unsafe { (OwnedFd::from_raw_fd(m), OwnedFd::from_raw_fd(s)) };
        set_cloexec_nonblock(master.as_raw_fd(), true)?;
        set_cloexec_nonblock(slave.as_raw_fd(), false)?;
        set_raw(slave.as_raw_fd())?;
        let slave_name = slave_path(master.as_raw_fd())?;
        publish(link, &slave_name)?;
        Ok(Pty {
            master,
            slave,
            slave_name,
            link: link.to_path_buf(),
        })
    }

    /// The published path.
    pub(crate) fn link(&self) -> &Path {
        &self.link
    }

    /// The slave device (`/dev/pts/N`).
    pub(crate) fn slave_name(&self) -> &Path {
        &self.slave_name
    }

    pub(crate) fn master_fd(&self) -> RawFd {
        self.master.as_raw_fd()
    }

    /// Writes what fits without blocking; returns the bytes written (fewer than asked when the
    /// host is not reading and the pty buffer is full).
    pub(crate) fn write(&self, bytes: &[u8]) -> io::Result<usize> {
        let mut done = 0;
        while done < bytes.len() {
            // SAFETY: the buffer is valid for its length; the master is open.
            let n = unsafe {
                libc::write(
                    self.master.as_raw_fd(),
                    bytes[done..].as_ptr().cast(),
                    bytes.len() - done,
                )
            };
            if n < 0 {
                let e = io::Error::last_os_error();
                match e.kind() {
                    io::ErrorKind::Interrupted => continue,
                    io::ErrorKind::WouldBlock => break,
                    _ => return Err(e),
                }
            }
            if n == 0 {
                break;
            }
            done += n as usize;
        }
        Ok(done)
    }

    /// Reads what the host wrote, without blocking; 0 when nothing is there.
    pub(crate) fn read(&self, buf: &mut [u8]) -> io::Result<usize> {
        loop {
            // SAFETY: the buffer is valid for its length; the master is open.
            let n =
                unsafe { libc::read(self.master.as_raw_fd(), buf.as_mut_ptr().cast(), buf.len()) };
            if n >= 0 {
                return Ok(n as usize);
            }
            let e = io::Error::last_os_error();
            match e.kind() {
                io::ErrorKind::Interrupted => continue,
                io::ErrorKind::WouldBlock => return Ok(0),
                _ => return Err(e),
            }
        }
    }

    /// Bytes written to the host and not read by it yet.
    pub(crate) fn unread(&self) -> usize {
        let mut n: libc::c_int = 0;
        // SAFETY: FIONREAD writes one int for a tty descriptor.
        let r = unsafe { libc::ioctl(self.slave.as_raw_fd(), libc::FIONREAD, &mut n) };
        if r < 0 { 0 } else { n.max(0) as usize }
    }

    /// Discards what the host has not read (the stale backlog of a host that is not reading).
    pub(crate) fn discard_unread(&self) {
        // SAFETY: tcflush on our slave descriptor; the input queue is shared with the host's.
        unsafe { libc::tcflush(self.slave.as_raw_fd(), libc::TCIFLUSH) };
    }

    /// The baud rate the host set on its end (the slave's termios), if it can be read.
    pub(crate) fn host_baud(&self) -> Option<u32> {
        // SAFETY: termios2 is plain data; TCGETS2 fills it for a tty (the master reports the
        // slave's settings).
        let mut t: libc::termios2 = unsafe { core::mem::zeroed() };
        let r = unsafe { libc::ioctl(self.master.as_raw_fd(), libc::TCGETS2, &mut t) };
        (r >= 0 && t.c_ospeed > 0).then_some(t.c_ospeed)
    }
}

impl Drop for Pty {
    fn drop(&mut self) {
        unpublish(&self.link, &self.slave_name);
    }
}

fn slave_path(master: RawFd) -> io::Result<PathBuf> {
    let mut buf = [0 as libc::c_char; 128];
    // SAFETY: ptsname_r writes a NUL-terminated name into the buffer of the given size.
    let r = unsafe { libc::ptsname_r(master, buf.as_mut_ptr(), buf.len()) };
    if r != 0 {
        return Err(io::Error::from_raw_os_error(r));
    }
    // SAFETY: ptsname_r succeeded, so buf holds a NUL-terminated string.
    let name = unsafe { CStr::from_ptr(buf.as_ptr()) };
    Ok(PathBuf::from(std::ffi::OsStr::from_bytes(name.to_bytes())))
}

/// Points `link` at `target` atomically (a temporary symlink renamed over it).
fn publish(link: &Path, target: &Path) -> io::Result<()> {
    if let Ok(meta) = std::fs::symlink_metadata(link)
        && !meta.file_type().is_symlink()
    {
        return Err(io::Error::new(
            io::ErrorKind::AlreadyExists,
            format!(
                "{} exists and is not a symlink; refusing to replace it with a simulated device",
                link.display()
            ),
        ));
    }
    let name = link
        .file_name()
        .ok_or_else(|| io::Error::new(io::ErrorKind::InvalidInput, "device path has no name"))?;
    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(name);
    tmp_name.push(format!(".{}.tmp", std::process::id()));
    let tmp = link.with_file_name(tmp_name);
    let _ = std::fs::remove_file(&tmp);
    std::os::unix::fs::symlink(target, &tmp)?;
    if let Err(e) = std::fs::rename(&tmp, link) {
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    Ok(())
}

/// Removes `link` if it still points at `target` (a newer device may own the path).
fn unpublish(link: &Path, target: &Path) {
    if std::fs::read_link(link).is_ok_and(|t| t == target) {
        let _ = std::fs::remove_file(link);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::{Read, Write};

    fn temp_dir(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("hw-mocks-pty-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn raw_bytes_both_ways_and_unread_count() {
        let dir = temp_dir("rw");
        let link = dir.join("dev");
        let pty = Pty::open(&link).unwrap();
        assert_eq!(std::fs::read_link(&link).unwrap(), pty.slave_name());
        let mut host = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .open(&link)
            .unwrap();
        // Bytes a cooked tty would mangle: CR, LF, ^C, ^D, 0xFF.
        let data = [0x0D, 0x0A, 0x03, 0x04, 0xFF, 0xAA, 0x55];
        assert_eq!(pty.write(&data).unwrap(), data.len());
        let t0 = std::time::Instant::now();
        while pty.unread() < data.len() && t0.elapsed().as_secs() < 2 {
            std::thread::yield_now();
        }
        assert_eq!(pty.unread(), data.len());
        let mut got = [0u8; 7];
        host.read_exact(&mut got).unwrap();
        assert_eq!(got, data);
        assert_eq!(pty.unread(), 0);
        host.write_all(&data).unwrap();
        let mut back = [0u8; 16];
        let mut n = 0;
        while n < data.len() && t0.elapsed().as_secs() < 2 {
            n += pty.read(&mut back[n..]).unwrap();
        }
        assert_eq!(&back[..n], &data, "no echo, no translation");
        assert_eq!(pty.host_baud(), Some(LINK_BAUD));
        drop(pty);
        assert!(std::fs::symlink_metadata(&link).is_err(), "path removed");
        let mut buf = [0u8; 1];
        assert!(
            matches!(host.read(&mut buf), Ok(0) | Err(_)),
            "reads fail once unplugged"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn refuses_to_replace_a_regular_file() {
        let dir = temp_dir("file");
        let link = dir.join("kobuki");
        std::fs::write(&link, b"not a device").unwrap();
        let err = Pty::open(&link).unwrap_err();
        assert!(err.to_string().contains("not a symlink"), "{err}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}

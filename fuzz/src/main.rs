//! The AFL++ harness: `facefactor-fuzz TARGET` reads AFL's inputs through
//! [`facefactor::fuzzing::run`]. A panic is a crash (afl's hook aborts), and so is any moment at
//! which live heap memory exceeds a bound derived from the input's size: a reader that believes a
//! header's claim of 10⁹ frames in a 1 KB file must be caught, not merely survive on a big machine.

use std::alloc::{GlobalAlloc, Layout, System};
use std::io::Write;
use std::sync::atomic::{AtomicUsize, Ordering};

use facefactor::fuzzing::{Target, run};

/// What any input may use: the harness and the libraries' fixed tables, plus 4 KiB per input byte
/// (a 64 KB input may use 320 MiB; a PNG inflates at most 1032:1).
const BASE_BYTES: usize = 64 << 20;
const PER_INPUT_BYTE: usize = 4096;

static LIVE: AtomicUsize = AtomicUsize::new(0);
static LIMIT: AtomicUsize = AtomicUsize::new(usize::MAX);

struct Bounded;

unsafe impl GlobalAlloc for Bounded {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let live = LIVE.fetch_add(layout.size(), Ordering::Relaxed) + layout.size();
        if live > LIMIT.load(Ordering::Relaxed) {
            over_limit(layout.size());
        }
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        LIVE.fetch_sub(layout.size(), Ordering::Relaxed);
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if new_size > layout.size() {
            let grow = new_size - layout.size();
            if LIVE.fetch_add(grow, Ordering::Relaxed) + grow > LIMIT.load(Ordering::Relaxed) {
                over_limit(new_size);
            }
        } else {
            LIVE.fetch_sub(layout.size() - new_size, Ordering::Relaxed);
        }
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

/// Aborts without allocating (the report goes out as fixed bytes).
fn over_limit(size: usize) -> ! {
    let mut digits = [0u8; 20];
    let mut n = size;
    let mut i = digits.len();
    loop {
        i -= 1;
        digits[i] = b'0' + (n % 10) as u8;
        n /= 10;
        if n == 0 {
            break;
        }
    }
    let mut err = std::io::stderr();
    let _ = err.write_all(b"facefactor-fuzz: allocation beyond the input's bound, requesting ");
    let _ = err.write_all(&digits[i..]);
    let _ = err.write_all(b" bytes\n");
    std::process::abort()
}

#[global_allocator]
static ALLOCATOR: Bounded = Bounded;

fn main() {
    let name = std::env::args().nth(1).unwrap_or_default();
    let Some(target) = Target::parse(&name) else {
        let names: Vec<&str> = Target::ALL.iter().map(|t| t.name()).collect();
        eprintln!("usage: facefactor-fuzz TARGET (one of {})", names.join(", "));
        std::process::exit(2);
    };
    let dir = tempfile::Builder::new().prefix("facefactor-fuzz-").tempdir_in(scratch()).expect("a scratch folder");
    afl::fuzz!(|data: &[u8]| {
        LIMIT.store(LIVE.load(Ordering::Relaxed) + BASE_BYTES + PER_INPUT_BYTE * data.len(), Ordering::Relaxed);
        run(target, data, dir.path()).expect("the scratch file is written and removed");
        LIMIT.store(usize::MAX, Ordering::Relaxed);
    });
}

/// Memory-backed where there is one: every execution writes its input as a file.
fn scratch() -> std::path::PathBuf {
    let shm = std::path::Path::new("/dev/shm");
    if shm.is_dir() { shm.into() } else { std::env::temp_dir() }
}

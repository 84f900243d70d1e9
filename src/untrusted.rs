//! Third-party parsers that panic on some malformed inputs (c3dio indexes without bounds checks;
//! gltf's validation and readers index before they check): here their panics become `None`,
//! quietly, so that a corrupt file is an error naming the file, never a crash or a stray message.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Mutex;

/// The panic hook is global: calls are serialised so that each restores the hook it found.
static HOOK: Mutex<()> = Mutex::new(());

/// Runs `f`, returning `None` if it panics; the default hook's message is silenced meanwhile.
pub(crate) fn catch<T>(f: impl FnOnce() -> T) -> Option<T> {
    let _one_at_a_time = HOOK.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let result = catch_unwind(AssertUnwindSafe(f));
    std::panic::set_hook(hook);
    result.ok()
}

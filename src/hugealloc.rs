//! The `sweep` binary's global allocator: large blocks on transparent huge
//! pages (2 MiB), everything else from the system allocator.
//!
//! Why: the pair stage gathers body data and pair records at random across
//! a few MB (the pair store is ~112 B × 8 pairs per sphere, 4.5 MB at
//! N = 5000). On 4 KiB pages that working set spans ~1300 pages, beyond the
//! first-level data TLB; on 2 MiB pages it is a handful. This machine's
//! kernel has transparent huge pages in `madvise` mode, so a block only gets
//! them if it is asked for (`madvise(MADV_HUGEPAGE)`) before it is touched.
//!
//! Rule: a block of at least [`THRESHOLD`] bytes (alignment ≤ 2 MiB) is an
//! anonymous mapping of its size rounded up to 2 MiB, 2 MiB-aligned, and,
//! while [`set_huge`] is on (the default), advised for huge pages. Smaller
//! blocks go to [`System`]. Cost: up to 2 MiB − 1 of address space and,
//! with huge pages, of memory per large block (a few tens of MB per process).
//! If the kernel refuses the advice, the block simply stays on small pages.
//! `sweep bench --ab-huge` measures the difference in one process.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, Ordering};

/// Blocks at least this large (bytes) are mapped by [`HugeAlloc`] itself.
pub const THRESHOLD: usize = 64 << 10;

/// The huge page size (bytes).
const HUGE: usize = 2 << 20;

/// Whether new large blocks are advised for huge pages (default). Blocks
/// already mapped keep their pages.
static ADVISE: AtomicBool = AtomicBool::new(true);

/// Benchmarks: advise new large blocks for huge pages (`true`, the default)
/// or leave them on small pages. Either way they are mapped the same way.
pub fn set_huge(on: bool) {
    ADVISE.store(on, Ordering::Relaxed);
}

/// The allocator (see the module docs).
pub struct HugeAlloc;

fn large(layout: &Layout) -> bool {
    layout.size() >= THRESHOLD && layout.align() <= HUGE
}

fn mapped_len(size: usize) -> usize {
    size.div_ceil(HUGE) * HUGE
}

/// A 2 MiB-aligned anonymous mapping of `mapped_len(size)` bytes, or null.
unsafe fn map(size: usize) -> *mut u8 {
    let len = mapped_len(size);
    // Map one huge page more, then trim the unaligned head and the tail.
    let raw = libc::mmap(
        std::ptr::null_mut(),
        len + HUGE,
        libc::PROT_READ | libc::PROT_WRITE,
        libc::MAP_PRIVATE | libc::MAP_ANONYMOUS,
        -1,
        0,
    );
    if raw == libc::MAP_FAILED {
        return std::ptr::null_mut();
    }
    let start = raw as usize;
    let aligned = start.div_ceil(HUGE) * HUGE;
    if aligned > start {
        libc::munmap(raw, aligned - start);
    }
    let tail = start + len + HUGE - (aligned + len);
    if tail > 0 {
        libc::munmap((aligned + len) as *mut libc::c_void, tail);
    }
    if ADVISE.load(Ordering::Relaxed) {
        // Advice only: on refusal the block keeps small pages.
        libc::madvise(aligned as *mut libc::c_void, len, libc::MADV_HUGEPAGE);
    }
    aligned as *mut u8
}

// SAFETY: large blocks are fresh private mappings (zero-filled, never shared),
// unmapped with the length they were mapped with; the rest is `System`.
unsafe impl GlobalAlloc for HugeAlloc {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if large(&layout) {
            map(layout.size())
        } else {
            System.alloc(layout)
        }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        if large(&layout) {
            // Anonymous mappings are zero-filled.
            map(layout.size())
        } else {
            System.alloc_zeroed(layout)
        }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        if large(&layout) {
            libc::munmap(ptr as *mut libc::c_void, mapped_len(layout.size()));
        } else {
            System.dealloc(ptr, layout)
        }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let new = Layout::from_size_align_unchecked(new_size, layout.align());
        match (large(&layout), large(&new)) {
            (false, false) => System.realloc(ptr, layout, new_size),
            // Growing within the same mapping.
            (true, true) if mapped_len(new_size) == mapped_len(layout.size()) => ptr,
            _ => {
                let p = self.alloc(new);
                if !p.is_null() {
                    std::ptr::copy_nonoverlapping(ptr, p, layout.size().min(new_size));
                    self.dealloc(ptr, layout);
                }
                p
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn large_blocks_are_aligned_zeroed_and_keep_their_contents() {
        let a = HugeAlloc;
        unsafe {
            let l = Layout::from_size_align(3 << 20, 64).unwrap();
            let p = a.alloc_zeroed(l);
            assert!(!p.is_null() && (p as usize).is_multiple_of(HUGE));
            assert!((0..l.size()).step_by(4096).all(|k| *p.add(k) == 0));
            for k in (0..l.size()).step_by(1000) {
                *p.add(k) = (k % 251) as u8;
            }
            // Grow across the mapping, then shrink below the threshold.
            let q = a.realloc(p, l, 5 << 20);
            assert!((0..l.size()).step_by(1000).all(|k| *q.add(k) == (k % 251) as u8));
            let l2 = Layout::from_size_align(5 << 20, 64).unwrap();
            let r = a.realloc(q, l2, 1000);
            assert!((0..1000).step_by(1000).all(|k| *r.add(k) == (k % 251) as u8));
            a.dealloc(r, Layout::from_size_align(1000, 64).unwrap());
            // Small blocks: the system allocator.
            let s = Layout::from_size_align(100, 8).unwrap();
            let p = a.alloc(s);
            *p = 7;
            let p = a.realloc(p, s, 200);
            assert_eq!(*p, 7);
            a.dealloc(p, Layout::from_size_align(200, 8).unwrap());
        }
    }
}

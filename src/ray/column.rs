//! `Column<T>`: one contiguous, 64-byte-aligned, LANES-padded field of a SoA queue.

use luch_kernels::simd::LANES;
use std::alloc::{alloc_zeroed, dealloc, Layout};
use std::ops::{Deref, DerefMut};

/// Cache-line alignment: a column never shares its first line with another allocation, and
/// every LANES-wide load of a 16-lane f32 vector is one aligned 64-byte line.
pub const ALIGN: usize = 64;

/// Round `n` up to a multiple of LANES.
#[inline]
pub fn padded(n: usize) -> usize {
    n.div_ceil(LANES) * LANES
}

/// A growable, 64-byte-aligned buffer of plain-old-data values. Its slice view always covers
/// the padded length (a multiple of LANES), so kernels may load whole lane groups.
pub struct Column<T: Copy> {
    ptr: *mut T,
    len: usize,
    cap: usize,
}

// SAFETY: a Column owns its buffer exclusively, like a Vec<T>.
unsafe impl<T: Copy + Send> Send for Column<T> {}
// SAFETY: shared access only hands out &[T].
unsafe impl<T: Copy + Sync> Sync for Column<T> {}

impl<T: Copy> Column<T> {
    pub const fn new() -> Self {
        Self {
            ptr: std::ptr::NonNull::dangling().as_ptr(),
            len: 0,
            cap: 0,
        }
    }

    fn layout(cap: usize) -> Layout {
        Layout::from_size_align(
            cap * std::mem::size_of::<T>(),
            ALIGN.max(std::mem::align_of::<T>()),
        )
        .expect("column too large")
    }

    /// Make room for at least `n` values (rounded up to LANES); keeps contents.
    pub fn reserve_total(&mut self, n: usize) {
        let n = padded(n);
        if n <= self.cap {
            return;
        }
        let cap = n.max(self.cap * 2);
        // SAFETY: the layout has non-zero size (cap ≥ LANES > 0 and T is not zero-sized for
        // the queue field types); the new buffer is zeroed, which is a valid bit pattern for
        // the numeric field types queues hold, and the old contents are copied in before the
        // old buffer is freed with its own layout.
        unsafe {
            assert!(std::mem::size_of::<T>() > 0);
            let p = alloc_zeroed(Self::layout(cap)) as *mut T;
            assert!(!p.is_null(), "out of memory for a queue column");
            if self.cap > 0 {
                std::ptr::copy_nonoverlapping(self.ptr, p, self.len);
                dealloc(self.ptr as *mut u8, Self::layout(self.cap));
            }
            self.ptr = p;
            self.cap = cap;
        }
    }

    /// Set the padded length to `padded(n)`, filling new slots with `fill`.
    pub fn resize(&mut self, n: usize, fill: T) {
        let n = padded(n);
        self.reserve_total(n);
        for i in self.len..n {
            // SAFETY: i < n ≤ cap.
            unsafe { self.ptr.add(i).write(fill) };
        }
        self.len = n;
    }

    /// Set the padded length to `padded(n)` without writing rows `0..n` (the caller is about
    /// to overwrite them; they hold whatever the buffer held, always initialised because
    /// buffers are allocated zeroed); only the padding `n..padded(n)` gets `fill`. This is
    /// what stages use: `resize` would first fill every new row, a memset the stage then
    /// overwrites (measured 3% of a render, docs/render-profile.md).
    pub fn set_len(&mut self, n: usize, fill: T) {
        let p = padded(n);
        self.reserve_total(p);
        self.len = p;
        for x in self[n..p].iter_mut() {
            *x = fill;
        }
    }

    /// Allocated capacity (values).
    pub fn capacity(&self) -> usize {
        self.cap
    }
}

impl<T: Copy> Default for Column<T> {
    fn default() -> Self {
        Self::new()
    }
}

impl<T: Copy> Drop for Column<T> {
    fn drop(&mut self) {
        if self.cap > 0 {
            // SAFETY: allocated in reserve_total with this layout.
            unsafe { dealloc(self.ptr as *mut u8, Self::layout(self.cap)) };
        }
    }
}

impl<T: Copy> Deref for Column<T> {
    type Target = [T];
    fn deref(&self) -> &[T] {
        // SAFETY: ptr is valid for len initialised values (or dangling with len 0).
        unsafe { std::slice::from_raw_parts(self.ptr, self.len) }
    }
}

impl<T: Copy> DerefMut for Column<T> {
    fn deref_mut(&mut self) -> &mut [T] {
        // SAFETY: as in deref, and &mut self gives exclusive access.
        unsafe { std::slice::from_raw_parts_mut(self.ptr, self.len) }
    }
}

impl<T: Copy + std::fmt::Debug> std::fmt::Debug for Column<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list().entries(self.iter()).finish()
    }
}

/// Declare a SoA work-item queue once: each field becomes a `Column`, all kept at the same
/// padded length, padding filled with the field's stated inert value.
///
/// ```ignore
/// soa! { pub struct RayQueue { pub ox: f32 = 0.0, pub path: u32 = u32::MAX } }
/// ```
#[macro_export]
macro_rules! soa {
    ($(#[$m:meta])* pub struct $name:ident {
        $( $(#[$fm:meta])* pub $f:ident : $t:ty = $fill:expr ),* $(,)?
    }) => {
        $(#[$m])*
        #[derive(Default, Debug)]
        pub struct $name {
            len: usize,
            $( $(#[$fm])* pub $f: $crate::ray::column::Column<$t>, )*
        }

        impl $name {
            /// An empty queue with room for `n` items.
            pub fn with_capacity(n: usize) -> Self {
                let mut q = Self::default();
                $( q.$f.reserve_total(n); )*
                q
            }

            /// Number of live items (the columns are padded beyond it to a LANES multiple).
            pub fn len(&self) -> usize {
                self.len
            }

            pub fn is_empty(&self) -> bool {
                self.len == 0
            }

            /// Set the live length to `n`; slots past the old length and the padding get the
            /// inert fill values.
            pub fn resize(&mut self, n: usize) {
                // Padding lanes of the old length become live: refill them.
                let old_padded = $crate::ray::column::padded(self.len);
                $(
                    self.$f.resize(self.len, $fill);
                    for x in self.$f[self.len..old_padded].iter_mut() { *x = $fill; }
                    self.$f.resize(n, $fill);
                    for x in self.$f[n..].iter_mut() { *x = $fill; }
                )*
                self.len = n;
            }

            /// Set the live length to `n` for a stage that writes every row `0..n` itself:
            /// no fill of the rows, only of the padding (see `Column::set_len`).
            pub fn set_len(&mut self, n: usize) {
                $( self.$f.set_len(n, $fill); )*
                self.len = n;
            }

            /// Empty the queue (capacity kept).
            pub fn clear(&mut self) {
                self.resize(0);
            }

            /// Make this queue `from`'s rows in the order `perm` (row k = `from`'s row
            /// `perm[k]`, every field), `perm.len()` rows: the one list of fields a reordering
            /// stage needs, kept here so that a field added to the queue is moved with it.
            pub fn gather_rows(&mut self, from: &Self, perm: &[u32]) {
                self.set_len(perm.len());
                $(
                    for (d, &s) in self.$f[..perm.len()].iter_mut().zip(perm) {
                        *d = from.$f[s as usize];
                    }
                )*
            }
        }
    };
}

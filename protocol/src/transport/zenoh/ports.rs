//! Typed ports over zenoh: each sample is the protocol's byte layout (PROTOCOL.md §3) as one
//! zenoh payload: an array sample is its [`DataHeader`] followed by its elements, a message
//! is the struct's bytes, an event is its id as a little-endian u64.

use std::collections::VecDeque;
use std::mem::{MaybeUninit, size_of};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use zenoh::Wait;
use zenoh::pubsub::{Publisher, Subscriber};

use super::node::Shared;
use crate::DataHeader;
use crate::transport::{Failure, Payload};

/// How long a publisher's first sample waits for its subscriber's declaration to arrive. The
/// participants subscribe before they say Hello, so in a run this passes at once; it covers
/// declarations that travel a different lane than data.
const MATCH_WAIT: Duration = Duration::from_secs(5);

/// A publisher that waits, once, until a subscriber matches.
struct Matched {
    publisher: Publisher<'static>,
    matched: AtomicBool,
}

impl Matched {
    fn new(publisher: Publisher<'static>) -> Arc<Matched> {
        Arc::new(Matched {
            publisher,
            matched: AtomicBool::new(false),
        })
    }

    fn put(&self, bytes: Vec<u8>) -> Result<(), Failure> {
        if !self.matched.load(Ordering::Relaxed) {
            let start = Instant::now();
            loop {
                let m = self
                    .publisher
                    .matching_status()
                    .wait()
                    .map_err(|e| Failure::zenoh(e.to_string()))?;
                if m.matching() {
                    self.matched.store(true, Ordering::Relaxed);
                    break;
                }
                if start.elapsed() > MATCH_WAIT {
                    // Sent anyway: the receiver's own timeout names the missing sample.
                    tracing::debug!(key = %self.publisher.key_expr(), "no subscriber matched");
                    break;
                }
                std::thread::sleep(Duration::from_millis(1));
            }
        }
        self.publisher
            .put(bytes)
            .wait()
            .map_err(|e| Failure::zenoh(e.to_string()))
    }
}

/// The payloads a subscriber received, oldest first. Filled by the subscriber's callback on
/// zenoh's thread, emptied by the port's owner.
pub(super) struct Inbox {
    queue: Mutex<VecDeque<Vec<u8>>>,
    /// Most payloads kept; beyond it the oldest is dropped (`None`: all are kept).
    limit: Option<usize>,
}

impl Inbox {
    pub(super) fn new(limit: Option<usize>) -> Arc<Inbox> {
        Arc::new(Inbox {
            queue: Mutex::new(VecDeque::new()),
            limit,
        })
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, VecDeque<Vec<u8>>> {
        self.queue.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Keeps a payload (the subscriber's callback).
    pub(super) fn push(&self, bytes: Vec<u8>) {
        let mut q = self.lock();
        if let Some(limit) = self.limit
            && q.len() >= limit
        {
            q.pop_front();
        }
        q.push_back(bytes);
    }

    fn pop(&self) -> Option<Vec<u8>> {
        self.lock().pop_front()
    }
}

/// The bytes of a wire value.
fn bytes_of<T: Payload>(values: &[T]) -> &[u8] {
    // SAFETY: a WireType is plain data without padding (its layout test pins every field), so
    // all of its bytes are initialised.
    unsafe { std::slice::from_raw_parts(values.as_ptr().cast::<u8>(), size_of_val(values)) }
}

/// `n` wire values read from `bytes` (which holds exactly their bytes), into aligned memory.
fn values_from<T: Payload>(bytes: &[u8], n: usize) -> Vec<T> {
    debug_assert_eq!(bytes.len(), n * size_of::<T>());
    let mut v: Vec<MaybeUninit<T>> = Vec::with_capacity(n);
    // SAFETY: the capacity holds n values; a WireType accepts every bit pattern, and all n·size
    // bytes are written before the length is set.
    unsafe {
        std::ptr::copy_nonoverlapping(bytes.as_ptr(), v.as_mut_ptr().cast::<u8>(), bytes.len());
        v.set_len(n);
        let mut v = std::mem::ManuallyDrop::new(v);
        Vec::from_raw_parts(v.as_mut_ptr().cast::<T>(), n, v.capacity())
    }
}

/// One wire value read from `bytes` (which holds exactly its bytes, at any alignment).
fn value_from<T: Payload>(bytes: &[u8]) -> T {
    assert_eq!(bytes.len(), size_of::<T>());
    // SAFETY: `bytes` holds size_of::<T>() bytes, read unaligned; a WireType accepts every bit
    // pattern.
    unsafe { std::ptr::read_unaligned(bytes.as_ptr().cast::<T>()) }
}

/// `n` wire values of all-zero bytes.
fn zeroed<T: Payload>(n: usize) -> Vec<T> {
    let mut v: Vec<T> = Vec::with_capacity(n);
    // SAFETY: the capacity holds n values, all their bytes are zeroed before the length is set,
    // and a WireType accepts every bit pattern.
    unsafe {
        std::ptr::write_bytes(v.as_mut_ptr(), 0, n);
        v.set_len(n);
    }
    v
}

/// Publisher of an array topic.
pub(crate) struct ArrayWriter<T: Payload> {
    publisher: Arc<Matched>,
    _t: std::marker::PhantomData<fn(T)>,
}

/// A sample being written: header and elements in this process's memory; [`Loan::send`]
/// copies them into one zenoh payload.
pub(crate) struct Loan<T: Payload> {
    header: DataHeader,
    data: Vec<T>,
    publisher: Arc<Matched>,
}

impl<T: Payload> ArrayWriter<T> {
    pub(super) fn new(publisher: Publisher<'static>) -> ArrayWriter<T> {
        ArrayWriter {
            publisher: Matched::new(publisher),
            _t: std::marker::PhantomData,
        }
    }

    /// A sample of `count` elements (zeroed).
    pub(crate) fn loan(&self, count: usize) -> Result<Loan<T>, Failure> {
        Ok(Loan {
            header: DataHeader::default(),
            data: zeroed(count),
            publisher: self.publisher.clone(),
        })
    }
}

impl<T: Payload> Loan<T> {
    /// The header, to be filled in.
    pub(crate) fn header_mut(&mut self) -> &mut DataHeader {
        &mut self.header
    }

    /// The elements, to be filled in.
    pub(crate) fn payload_mut(&mut self) -> &mut [T] {
        &mut self.data
    }

    /// Sends header and elements as one payload.
    pub(crate) fn send(self) -> Result<(), Failure> {
        let header = std::slice::from_ref(&self.header);
        let mut bytes = Vec::with_capacity(size_of::<DataHeader>() + size_of_val(&*self.data));
        bytes.extend_from_slice(bytes_of(header));
        bytes.extend_from_slice(bytes_of(&self.data));
        self.publisher.put(bytes)
    }
}

/// Subscriber of an array topic: every sample is kept (data is never dropped).
pub(crate) struct ArrayReader<T: Payload> {
    pub(super) key: String,
    pub(super) inbox: Arc<Inbox>,
    pub(super) _subscriber: Subscriber<()>,
    pub(super) _t: std::marker::PhantomData<fn() -> T>,
}

/// A received array sample (copied out of the zenoh payload, aligned).
pub(crate) struct ArraySample<T: Payload> {
    header: DataHeader,
    data: Vec<T>,
}

impl<T: Payload> ArrayReader<T> {
    /// The next sample, if one arrived. A payload that is not a header and whole elements is
    /// an error naming its length.
    pub(crate) fn receive(&self) -> Result<Option<ArraySample<T>>, Failure> {
        let Some(bytes) = self.inbox.pop() else {
            return Ok(None);
        };
        let h = size_of::<DataHeader>();
        if bytes.len() < h || !(bytes.len() - h).is_multiple_of(size_of::<T>()) {
            return Err(Failure::zenoh(format!(
                "a {}-byte sample on {} is not a {h}-byte header and whole {}-byte elements",
                bytes.len(),
                self.key,
                size_of::<T>()
            )));
        }
        let header = value_from::<DataHeader>(&bytes[..h]);
        let n = (bytes.len() - h) / size_of::<T>();
        Ok(Some(ArraySample {
            header,
            data: values_from(&bytes[h..], n),
        }))
    }
}

impl<T: Payload> ArraySample<T> {
    /// The header as sent.
    pub(crate) fn header(&self) -> &DataHeader {
        &self.header
    }

    /// The elements as sent.
    pub(crate) fn payload(&self) -> &[T] {
        &self.data
    }
}

/// Publisher of a message topic; holds the topic's publisher token while it lives.
pub(crate) struct MessageWriter<M: Payload> {
    publisher: Arc<Matched>,
    _token: zenoh::liveliness::LivelinessToken,
    _m: std::marker::PhantomData<fn(M)>,
}

impl<M: Payload> MessageWriter<M> {
    pub(super) fn new(
        publisher: Publisher<'static>,
        token: zenoh::liveliness::LivelinessToken,
    ) -> MessageWriter<M> {
        MessageWriter {
            publisher: Matched::new(publisher),
            _token: token,
            _m: std::marker::PhantomData,
        }
    }

    /// Sends a copy of `m`.
    pub(crate) fn send(&self, m: M) -> Result<(), Failure> {
        self.publisher
            .put(bytes_of(std::slice::from_ref(&m)).to_vec())
    }
}

/// Subscriber of a message topic. Like the shared-memory topic's safe overflow, a reader that
/// fell [`crate::transport::MESSAGES_IN_FLIGHT`] behind loses the oldest, and the sender never
/// blocks.
pub(crate) struct MessageReader<M: Payload> {
    pub(super) key: String,
    pub(super) inbox: Arc<Inbox>,
    pub(super) _subscriber: Subscriber<()>,
    pub(super) _m: std::marker::PhantomData<fn() -> M>,
}

impl<M: Payload> MessageReader<M> {
    /// A copy of the next message, if one arrived; a payload of another size is an error.
    pub(crate) fn receive(&self) -> Result<Option<M>, Failure> {
        let Some(bytes) = self.inbox.pop() else {
            return Ok(None);
        };
        if bytes.len() != size_of::<M>() {
            return Err(Failure::zenoh(format!(
                "a {}-byte message on {}, expected {} bytes",
                bytes.len(),
                self.key,
                size_of::<M>()
            )));
        }
        Ok(Some(value_from::<M>(&bytes)))
    }
}

/// Notifier of an event topic: nothing to send, since every sample that arrives wakes its
/// receiver's listener by itself ([`Shared::arrival`]).
pub(crate) struct Notifier;

impl Notifier {
    /// Wakes the listeners: the samples sent before did.
    pub(crate) fn notify(&self) -> Result<(), Failure> {
        Ok(())
    }

    /// As [`Notifier::notify`]; the id only matters to shared memory.
    pub(crate) fn notify_with(&self, _id: usize) -> Result<(), Failure> {
        Ok(())
    }
}

/// Listener of this process: woken by any sample that arrives for it and by any token that
/// goes.
pub(crate) struct Listener {
    shared: Arc<Shared>,
    seen: AtomicU64,
}

impl Listener {
    pub(super) fn new(shared: Arc<Shared>) -> Listener {
        let seen = AtomicU64::new(shared.arrivals());
        Listener { shared, seen }
    }

    /// Sleeps until something arrived since the last wait returned, or `timeout`.
    pub(crate) fn wait(&self, timeout: Duration) -> Result<(), Failure> {
        let now = self
            .shared
            .wait_past(self.seen.load(Ordering::Relaxed), timeout);
        self.seen.store(now, Ordering::Relaxed);
        Ok(())
    }
}

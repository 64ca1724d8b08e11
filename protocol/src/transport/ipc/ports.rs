//! Typed ports over iceoryx2: array publishers and subscribers (a [`DataHeader`] and a slice),
//! message publishers and subscribers (one fixed-size value), notifiers and listeners.

use std::mem::MaybeUninit;
use std::time::Duration;

use iceoryx2::port::listener::ListenerWaitError;
use iceoryx2::prelude::*;
use iceoryx2::sample::Sample;
use iceoryx2::sample_mut_uninit::SampleMutUninit;

use super::type_names::Payload;
use crate::DataHeader;
use crate::transport::Failure;

/// Publisher of an array topic.
pub(crate) struct ArrayWriter<T: Payload> {
    pub(super) publisher: iceoryx2::port::publisher::Publisher<ipc::Service, [T], DataHeader>,
}

/// A sample being written: header and elements live in shared memory already; [`Loan::send`]
/// hands them to the subscriber without a copy.
pub(crate) struct Loan<T: Payload> {
    sample: SampleMutUninit<ipc::Service, [MaybeUninit<T>], DataHeader>,
}

impl<T: Payload> ArrayWriter<T> {
    /// Loans a sample of `count` elements (at most the capacity the writer was made for).
    pub(crate) fn loan(&self, count: usize) -> Result<Loan<T>, Failure> {
        let sample = self
            .publisher
            .loan_slice_uninit(count)
            .map_err(Failure::new)?;
        Ok(Loan { sample })
    }
}

impl<T: Payload> Loan<T> {
    /// The header, to be filled in.
    pub(crate) fn header_mut(&mut self) -> &mut DataHeader {
        self.sample.user_header_mut()
    }

    /// The elements, to be filled in; they hold whatever the chunk held before.
    pub(crate) fn payload_mut(&mut self) -> &mut [T] {
        let payload = self.sample.payload_mut();
        // SAFETY: T is a WireType (every bit pattern is a valid value) and the chunk is mapped
        // shared memory whose bytes are initialised (zero pages from the kernel, or an earlier
        // sample), so viewing it as [T] is sound; no memset pass is needed, which keeps the
        // exchange independent of the payload size.
        unsafe { std::slice::from_raw_parts_mut(payload.as_mut_ptr().cast::<T>(), payload.len()) }
    }

    /// Sends the sample (header and elements as they are now).
    pub(crate) fn send(self) -> Result<(), Failure> {
        // SAFETY: as in `payload_mut`: every element is a valid T whatever was written.
        let sample = unsafe { self.sample.assume_init() };
        sample.send().map_err(Failure::new)?;
        Ok(())
    }
}

/// Subscriber of an array topic.
pub(crate) struct ArrayReader<T: Payload> {
    pub(super) subscriber: iceoryx2::port::subscriber::Subscriber<ipc::Service, [T], DataHeader>,
}

/// A received array sample; it stays in shared memory (borrowed from the publisher) until
/// dropped.
pub(crate) struct ArraySample<T: Payload> {
    sample: Sample<ipc::Service, [T], DataHeader>,
}

impl<T: Payload> ArrayReader<T> {
    /// The next sample, if one arrived.
    pub(crate) fn receive(&self) -> Result<Option<ArraySample<T>>, Failure> {
        let sample = self.subscriber.receive().map_err(Failure::new)?;
        Ok(sample.map(|sample| ArraySample { sample }))
    }
}

impl<T: Payload> ArraySample<T> {
    /// The header as sent.
    pub(crate) fn header(&self) -> &DataHeader {
        self.sample.user_header()
    }

    /// The elements as sent.
    pub(crate) fn payload(&self) -> &[T] {
        self.sample.payload()
    }
}

/// Publisher of a message topic.
pub(crate) struct MessageWriter<M: Payload> {
    pub(super) publisher: iceoryx2::port::publisher::Publisher<ipc::Service, M, ()>,
}

impl<M: Payload> MessageWriter<M> {
    /// Sends a copy of `m`.
    pub(crate) fn send(&self, m: M) -> Result<(), Failure> {
        self.publisher.send_copy(m).map_err(Failure::new)?;
        Ok(())
    }
}

/// Subscriber of a message topic.
pub(crate) struct MessageReader<M: Payload> {
    pub(super) subscriber: iceoryx2::port::subscriber::Subscriber<ipc::Service, M, ()>,
}

impl<M: Payload> MessageReader<M> {
    /// A copy of the next message, if one arrived.
    pub(crate) fn receive(&self) -> Result<Option<M>, Failure> {
        let sample = self.subscriber.receive().map_err(Failure::new)?;
        Ok(sample.map(|s| *s.payload()))
    }
}

/// Notifier of an event service.
pub(crate) struct Notifier {
    pub(super) notifier: iceoryx2::port::notifier::Notifier<ipc::Service>,
}

impl Notifier {
    /// Wakes the listeners (default event id).
    pub(crate) fn notify(&self) -> Result<(), Failure> {
        self.notifier.notify().map_err(Failure::new)?;
        Ok(())
    }

    /// Wakes the listeners with event id `id`.
    pub(crate) fn notify_with(&self, id: usize) -> Result<(), Failure> {
        self.notifier
            .notify_with_custom_event_id(EventId::new(id))
            .map_err(Failure::new)?;
        Ok(())
    }
}

/// Listener of an event service.
pub(crate) struct Listener {
    pub(super) listener: iceoryx2::port::listener::Listener<ipc::Service>,
}

impl Listener {
    /// Sleeps until a notification or `timeout`. A signal that interrupts the wait (e.g.
    /// Ctrl-C, handled by the caller's own flag) counts as an ordinary wake-up.
    pub(crate) fn wait(&self, timeout: Duration) -> Result<(), Failure> {
        match self.listener.timed_wait(|_| {}, timeout) {
            Ok(_) | Err(ListenerWaitError::InterruptSignal) => Ok(()),
            Err(e) => Err(Failure::new(e)),
        }
    }
}

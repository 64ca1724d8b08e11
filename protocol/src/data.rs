//! The per-step arrays exchanged directly between the solvers, zero-copy: the interface (once),
//! the forces (dem -> fem) and the kinematics (fem -> dem). Each side gets one link type,
//! [`FemLink`] or [`DemLink`], that owns its ports and checks every received header.

use std::fmt::Debug;

use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::sample::Sample;

use crate::participant::Participant;
use crate::transport::{self, DataService, Mode};
use crate::{DataHeader, Error, Kinematics, Role, Triangle, Vec3};

/// Plain-old-data element types of the array topics: `#[repr(C)]` aggregates of `f64`/`u32`
/// for which every bit pattern is a valid value.
///
/// # Safety
/// Implement only for such types.
pub unsafe trait Pod: ZeroCopySend + Debug + Copy + 'static {
    /// The first non-finite floating-point component of a slice, as (element index, value).
    fn first_non_finite(s: &[Self]) -> Option<(usize, f64)>;
}

/// Index and value of the first non-finite f64 of elements of `n` f64s each. A branch-free
/// integer pass first (a value is NaN or infinite iff its 11 exponent bits are all set; integer
/// sums vectorise, a floating-point fold would not), the search only if that finds one.
fn first_non_finite_f64<const N: usize>(flat: &[[f64; N]]) -> Option<(usize, f64)> {
    const EXP: u64 = 0x7ff0_0000_0000_0000;
    let bad = flat
        .iter()
        .flatten()
        .fold(0u64, |n, v| n + ((v.to_bits() & EXP) == EXP) as u64);
    if bad == 0 {
        return None;
    }
    flat.iter()
        .enumerate()
        .find_map(|(i, e)| e.iter().copied().find(|v| !v.is_finite()).map(|v| (i, v)))
}

// SAFETY: [f64; 3], every bit pattern valid.
unsafe impl Pod for Vec3 {
    fn first_non_finite(s: &[Self]) -> Option<(usize, f64)> {
        // SAFETY: Vec3 is repr(C) { [f64; 3] }: same layout as [f64; 3].
        let flat = unsafe { std::slice::from_raw_parts(s.as_ptr().cast::<[f64; 3]>(), s.len()) };
        first_non_finite_f64(flat)
    }
}

// SAFETY: two [f64; 3], every bit pattern valid.
unsafe impl Pod for Kinematics {
    fn first_non_finite(s: &[Self]) -> Option<(usize, f64)> {
        // SAFETY: Kinematics is repr(C) { [f64; 3], [f64; 3] }: same layout as [f64; 6].
        let flat = unsafe { std::slice::from_raw_parts(s.as_ptr().cast::<[f64; 6]>(), s.len()) };
        first_non_finite_f64(flat)
    }
}

// SAFETY: [u32; 3], every bit pattern valid.
unsafe impl Pod for Triangle {
    fn first_non_finite(_: &[Self]) -> Option<(usize, f64)> {
        None
    }
}

/// Publisher of one array topic, sized for a fixed element count.
pub struct ArrayPublisher<T: Pod> {
    topic: &'static str,
    run_tag: u64,
    capacity: usize,
    publisher: Publisher<ipc::Service, [T], DataHeader>,
}

impl<T: Pod> ArrayPublisher<T> {
    fn new(
        topic: &'static str,
        run_tag: u64,
        service: &DataService<T>,
        capacity: usize,
    ) -> Result<Self, Error> {
        let publisher = service
            .publisher_builder()
            .initial_max_slice_len(capacity.max(1))
            .max_loaned_samples(1)
            .backpressure_strategy(BackpressureStrategy::RetryUntilDelivered)
            .set_backpressure_handler(transport::backpressure)
            .create()
            .map_err(|e| Error::ipc(format!("creating {topic} publisher"), e))?;
        Ok(ArrayPublisher {
            topic,
            run_tag,
            capacity,
            publisher,
        })
    }

    /// Publishes `count` elements for `step` at `time`. `fill` writes them straight into shared
    /// memory; it must write every element (the slice holds whatever the chunk held before).
    pub fn publish(
        &self,
        step: u64,
        time: f64,
        count: usize,
        fill: impl FnOnce(&mut [T]),
    ) -> Result<(), Error> {
        if count > self.capacity {
            return Err(Error::Capacity {
                topic: self.topic,
                count,
                capacity: self.capacity,
            });
        }
        let mut sample = self
            .publisher
            .loan_slice_uninit(count)
            .map_err(|e| Error::ipc(format!("loaning {} sample", self.topic), e))?;
        *sample.user_header_mut() = DataHeader {
            run_tag: self.run_tag,
            step,
            time,
            count: count as u64,
        };
        // SAFETY: T is Pod (every bit pattern is a valid value) and the chunk is mapped shared
        // memory whose bytes are initialised (zero pages from the kernel, or an earlier sample),
        // so viewing it as [T] is sound; no memset pass is needed, which keeps the exchange
        // independent of the payload size.
        let sample = unsafe {
            let payload = sample.payload_mut();
            fill(std::slice::from_raw_parts_mut(
                payload.as_mut_ptr().cast::<T>(),
                payload.len(),
            ));
            sample.assume_init()
        };
        sample
            .send()
            .map_err(|e| Error::ipc(format!("sending {} for step {step}", self.topic), e))?;
        Ok(())
    }
}

/// A received array; the payload stays in shared memory until this is dropped.
pub struct Received<T: ZeroCopySend + Debug + 'static> {
    sample: Sample<ipc::Service, [T], DataHeader>,
}

impl<T: ZeroCopySend + Debug + 'static> Received<T> {
    /// The elements.
    pub fn data(&self) -> &[T] {
        self.sample.payload()
    }
    /// The header.
    pub fn header(&self) -> &DataHeader {
        self.sample.user_header()
    }
}

/// Subscriber of one array topic; every received sample's header is checked.
pub struct ArraySubscriber<T: ZeroCopySend + Debug + 'static> {
    topic: &'static str,
    from: Role,
    run_tag: u64,
    subscriber: Subscriber<ipc::Service, [T], DataHeader>,
}

impl<T: Pod> ArraySubscriber<T> {
    fn new(
        topic: &'static str,
        from: Role,
        run_tag: u64,
        service: &DataService<T>,
    ) -> Result<Self, Error> {
        let subscriber = service
            .subscriber_builder()
            .create()
            .map_err(|e| Error::ipc(format!("creating {topic} subscriber"), e))?;
        Ok(ArraySubscriber {
            topic,
            from,
            run_tag,
            subscriber,
        })
    }

    /// Takes the next sample, which must be tagged `step`: anything else (no sample, another
    /// step, another run, a wrong count, a non-finite value) is an error naming the sender.
    pub fn take(&self, step: u64) -> Result<Received<T>, Error> {
        let sample = self
            .subscriber
            .receive()
            .map_err(|e| Error::ipc(format!("receiving {}", self.topic), e))?
            .ok_or(Error::Missing {
                topic: self.topic,
                from: self.from,
                step,
            })?;
        let h = *sample.user_header();
        if h.run_tag != self.run_tag {
            return Err(Error::WrongRun {
                topic: self.topic,
                from: self.from,
                expected: self.run_tag,
                got: h.run_tag,
            });
        }
        if h.step != step {
            return Err(Error::WrongStep {
                topic: self.topic,
                from: self.from,
                expected: step,
                got: h.step,
            });
        }
        if h.count as usize != sample.payload().len() {
            return Err(Error::CountMismatch {
                topic: self.topic,
                from: self.from,
                step,
                header: h.count,
                payload: sample.payload().len(),
            });
        }
        if let Some((index, value)) = T::first_non_finite(sample.payload()) {
            return Err(Error::NonFinite {
                topic: self.topic,
                from: self.from,
                step,
                index,
                value,
            });
        }
        Ok(Received { sample })
    }
}

/// The FEM interface as the DEM receives it.
#[derive(Debug, Clone, PartialEq)]
pub struct Interface {
    /// Reference coordinates of the interface nodes (m, global frame).
    pub nodes: Vec<[f64; 3]>,
    /// Triangles as indices into `nodes`, counter-clockwise seen from outside the FEM body.
    pub triangles: Vec<[u32; 3]>,
}

/// Services shared by both links.
struct DataServices {
    nodes: DataService<Vec3>,
    triangles: DataService<Triangle>,
    forces: DataService<Vec3>,
    kinematics: DataService<Kinematics>,
}

impl DataServices {
    fn open(p: &Participant) -> Result<Self, Error> {
        let run = p.run();
        let node = p.node();
        Ok(DataServices {
            nodes: transport::data_service(node, &run.interface_nodes(), Mode::Open)?,
            triangles: transport::data_service(node, &run.interface_triangles(), Mode::Open)?,
            forces: transport::data_service(node, &run.forces(), Mode::Open)?,
            kinematics: transport::data_service(node, &run.kinematics(), Mode::Open)?,
        })
    }
}

/// The FEM side's data ports.
pub struct FemLink {
    run_tag: u64,
    services: DataServices,
    forces: ArraySubscriber<Vec3>,
    kinematics: Option<ArrayPublisher<Kinematics>>,
    interface: Option<(ArrayPublisher<Vec3>, ArrayPublisher<Triangle>)>,
    n_nodes: usize,
}

impl FemLink {
    /// Opens the data services and subscribes to the forces (before Hello, so that the DEM's
    /// first forces can never be dropped for want of a subscriber).
    pub fn new(p: &Participant) -> Result<Self, Error> {
        let services = DataServices::open(p)?;
        let forces = ArraySubscriber::new("forces", Role::Dem, p.run_tag(), &services.forces)?;
        Ok(FemLink {
            run_tag: p.run_tag(),
            services,
            forces,
            kinematics: None,
            interface: None,
            n_nodes: 0,
        })
    }

    /// Publishes the interface (once, during setup) and sizes the kinematics publisher for it.
    pub fn publish_interface(
        &mut self,
        nodes: &[[f64; 3]],
        triangles: &[[u32; 3]],
    ) -> Result<(), Error> {
        if let Some(bad) = triangles
            .iter()
            .flatten()
            .find(|&&i| i as usize >= nodes.len())
        {
            return Err(Error::Protocol(format!(
                "interface triangle refers to node {bad}, but there are only {} nodes",
                nodes.len()
            )));
        }
        let np = ArrayPublisher::new(
            "interface nodes",
            self.run_tag,
            &self.services.nodes,
            nodes.len(),
        )?;
        let tp = ArrayPublisher::new(
            "interface triangles",
            self.run_tag,
            &self.services.triangles,
            triangles.len(),
        )?;
        np.publish(0, 0.0, nodes.len(), |out| {
            for (o, n) in out.iter_mut().zip(nodes) {
                o.v = *n;
            }
        })?;
        tp.publish(0, 0.0, triangles.len(), |out| {
            for (o, t) in out.iter_mut().zip(triangles) {
                o.nodes = *t;
            }
        })?;
        self.interface = Some((np, tp));
        self.kinematics = Some(ArrayPublisher::new(
            "kinematics",
            self.run_tag,
            &self.services.kinematics,
            nodes.len(),
        )?);
        self.n_nodes = nodes.len();
        Ok(())
    }

    /// Number of interface nodes published.
    pub fn n_nodes(&self) -> usize {
        self.n_nodes
    }

    /// Publishes the kinematics x_k, v_k tagged `step` = k at `time` = t_k.
    pub fn publish_kinematics(
        &self,
        step: u64,
        time: f64,
        fill: impl FnOnce(&mut [Kinematics]),
    ) -> Result<(), Error> {
        let p = self
            .kinematics
            .as_ref()
            .ok_or_else(|| Error::Protocol("kinematics published before the interface".into()))?;
        p.publish(step, time, self.n_nodes, fill)
    }

    /// Takes the forces computed by DEM step `step`.
    pub fn receive_forces(&self, step: u64) -> Result<Received<Vec3>, Error> {
        let r = self.forces.take(step)?;
        if r.data().len() != self.n_nodes {
            return Err(Error::CountMismatch {
                topic: "forces",
                from: Role::Dem,
                step,
                header: self.n_nodes as u64,
                payload: r.data().len(),
            });
        }
        Ok(r)
    }
}

/// The DEM side's data ports.
pub struct DemLink {
    run_tag: u64,
    services: DataServices,
    nodes: ArraySubscriber<Vec3>,
    triangles: ArraySubscriber<Triangle>,
    kinematics: ArraySubscriber<Kinematics>,
    forces: Option<ArrayPublisher<Vec3>>,
    n_nodes: usize,
}

impl DemLink {
    /// Opens the data services and subscribes to the interface and the kinematics (before Hello).
    pub fn new(p: &Participant) -> Result<Self, Error> {
        let services = DataServices::open(p)?;
        let tag = p.run_tag();
        Ok(DemLink {
            run_tag: tag,
            nodes: ArraySubscriber::new("interface nodes", Role::Fem, tag, &services.nodes)?,
            triangles: ArraySubscriber::new(
                "interface triangles",
                Role::Fem,
                tag,
                &services.triangles,
            )?,
            kinematics: ArraySubscriber::new("kinematics", Role::Fem, tag, &services.kinematics)?,
            services,
            forces: None,
            n_nodes: 0,
        })
    }

    /// Takes the interface the FEM published during its setup (the orchestrator sets the FEM up
    /// first, so it is there) and sizes the forces publisher for it.
    pub fn receive_interface(&mut self) -> Result<Interface, Error> {
        let nodes: Vec<[f64; 3]> = self.nodes.take(0)?.data().iter().map(|v| v.v).collect();
        let triangles: Vec<[u32; 3]> = self
            .triangles
            .take(0)?
            .data()
            .iter()
            .map(|t| t.nodes)
            .collect();
        if let Some(bad) = triangles
            .iter()
            .flatten()
            .find(|&&i| i as usize >= nodes.len())
        {
            return Err(Error::Protocol(format!(
                "interface triangle refers to node {bad}, but the FEM sent {} nodes",
                nodes.len()
            )));
        }
        self.forces = Some(ArrayPublisher::new(
            "forces",
            self.run_tag,
            &self.services.forces,
            nodes.len(),
        )?);
        self.n_nodes = nodes.len();
        Ok(Interface { nodes, triangles })
    }

    /// Takes the kinematics x_k tagged `step` = k.
    pub fn receive_kinematics(&self, step: u64) -> Result<Received<Kinematics>, Error> {
        let r = self.kinematics.take(step)?;
        if r.data().len() != self.n_nodes {
            return Err(Error::CountMismatch {
                topic: "kinematics",
                from: Role::Fem,
                step,
                header: self.n_nodes as u64,
                payload: r.data().len(),
            });
        }
        Ok(r)
    }

    /// Publishes the forces of DEM step `step` (one per interface node, N, on the FEM nodes).
    pub fn publish_forces(
        &self,
        step: u64,
        time: f64,
        fill: impl FnOnce(&mut [Vec3]),
    ) -> Result<(), Error> {
        let p = self.forces.as_ref().ok_or_else(|| {
            Error::Protocol("forces published before the interface was received".into())
        })?;
        p.publish(step, time, self.n_nodes, fill)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn non_finite_values_are_found_with_their_index() {
        let mut k = vec![Kinematics::default(); 100];
        assert_eq!(Kinematics::first_non_finite(&k), None);
        k[37].velocity[2] = f64::INFINITY;
        k[80].position[0] = f64::NAN;
        assert_eq!(Kinematics::first_non_finite(&k), Some((37, f64::INFINITY)));
        let mut v = vec![
            Vec3 {
                v: [1e300, -1e300, 0.0]
            };
            10
        ];
        // Large finite values must not overflow the probe into a false alarm.
        assert_eq!(Vec3::first_non_finite(&v), None);
        v[9].v[1] = f64::NEG_INFINITY;
        assert_eq!(Vec3::first_non_finite(&v), Some((9, f64::NEG_INFINITY)));
    }
}

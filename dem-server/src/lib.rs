//! The dem solver library (work in progress; see the open issue).

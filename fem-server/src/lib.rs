//! The fem solver library (work in progress; see the open issue).

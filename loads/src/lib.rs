//! krossa-loads (work in progress).

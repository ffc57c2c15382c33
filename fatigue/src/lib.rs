//! krossa-fatigue (work in progress).

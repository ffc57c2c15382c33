//! krossa-dem (in progress).

//! Robot descriptions from URDF (STUB — being written).

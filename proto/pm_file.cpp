// TEMPORARY placeholder (proto is being written).

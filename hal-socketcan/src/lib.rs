//! SocketCAN transport for the firmware node (in progress).

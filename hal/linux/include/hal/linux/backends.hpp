// Linux implementations of the HAL, one header per interface (hal/X.hpp ↔ hal/linux/X.hpp):
// i2c-dev (I2C_RDWR, or SMBus transactions where the adapter is SMBus-only), libgpiod v1.6
// rising-edge events for data ready, CLOCK_MONOTONIC, a termios serial port (or any
// file/pty/pipe) as the byte sink, a tty/pty/socket as the byte source, a file as storage. This header includes them all.
#pragma once

#include "hal/linux/byte_sink.hpp"
#include "hal/linux/byte_source.hpp"
#include "hal/linux/clock.hpp"
#include "hal/linux/data_ready.hpp"
#include "hal/linux/i2c.hpp"
#include "hal/linux/storage.hpp"

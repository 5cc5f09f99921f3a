/* Umbrella header of the filtercam protocol codec (target fcproto): include this one.
 * SPDX-License-Identifier: MIT */
#ifndef FCPROTO_FCPROTO_H
#define FCPROTO_FCPROTO_H

#include "fcproto/client.h"
#include "fcproto/codes.h"
#include "fcproto/crc.h"
#include "fcproto/frame.h"
#include "fcproto/messages.h"
#include "fcproto/replay.h"
#include "fcproto/server.h"
#include "fcproto/stream.h"
#include "fcproto/usb.h"
#include "fcproto/version.h"

#endif

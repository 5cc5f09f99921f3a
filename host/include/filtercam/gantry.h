/* SPDX-License-Identifier: MIT */
/* The gantry controller client of libfiltercam: sessions, typed commands, events, clock mapping, reconnection. */
#ifndef FILTERCAM_GANTRY_H
#define FILTERCAM_GANTRY_H

#include <stddef.h>
#include <stdint.h>

#include "fcproto/messages.h"
#include "filtercam/device.h"
#include "filtercam/transport.h"

#ifdef __cplusplus
extern "C" {
#endif

/*
 * A gantry handle is one session with one controller over one transport (USB, the simulator's socket, or an
 * in-process simulator). The protocol's message structs (fcp_<name>_msg_t, fcproto/messages.h) are used as
 * they are for command arguments and results: the message table is the single source of field names and units.
 *
 * Reliability (PROTOCOL.md, fcproto/client.h): each request gets the next sequence number; the response is
 * matched by it; a request unanswered within its table timeout + FCP_LINK_MARGIN_US is retransmitted byte for
 * byte up to FCP_MAX_RETRIES times (the device answers a retransmission from its replay cache, never executing
 * it twice); then the call fails with FC_ERR_TIMEOUT. At most FCP_MAX_OUTSTANDING requests are in flight;
 * further callers wait for a free slot.
 *
 * Threads. fc_gantry_open starts two threads per handle:
 *   the I/O thread reads the transport, matches responses, queues events, retransmits, sends heartbeats and
 *     clock queries, detects an unplug and reopens the device by serial number;
 *   the worker thread runs event callbacks and the re-synchronisation after a reconnect (IDENTIFY, GET_STATUS).
 * Every fc_gantry_* function except fc_gantry_close may be called from any thread concurrently, including
 * from inside an event callback (callbacks run on the worker thread, never on the I/O thread, and never with a
 * library lock held). fc_gantry_close must not race other calls on the same handle and must not be called from
 * a callback. Different handles share nothing.
 *
 * Results (fc_result): 0 success; < 0 an FC_ERR_*; > 0 the protocol error code the device answered with (ERROR
 * response; nothing was executed). fc_gantry_last_error() gives the details of the calling thread's last
 * failure (ERROR fields, version-mismatch text).
 *
 * Unplug and replug. When the transport reports the device gone, every call in flight and every later call
 * fails with FC_ERR_DISCONNECTED and an FC_EVENT_DISCONNECTED event is queued. The I/O thread keeps trying
 * to reopen the controller with the same serial number; once it is back the worker re-identifies it and reads
 * its status, queues FC_EVENT_RECONNECTED carrying that STATUS_RSP (homed_mask 0 after a reset or power loss:
 * positions are lost and moves are refused until HOME), and calls work again. fc_gantry_wait_connected waits
 * for that.
 */
typedef struct fc_gantry fc_gantry;

/** Kinds of fc_gantry_event. */
typedef enum fc_event_kind {
    FC_EVENT_DEVICE = 0,       /**< a protocol event: msg.id is MOVE_DONE, HOMED, TRIGGER_FIRED, LIMIT_HIT, FAULT,
                                    WATCHDOG_EXPIRED, QUEUE_LOW or STATE_CHANGED */
    FC_EVENT_DISCONNECTED = 1, /**< the device went away */
    FC_EVENT_RECONNECTED = 2,  /**< the device is back; msg is its STATUS_RSP (true state, position lost or not) */
    FC_EVENT_LOST = 3,         /**< `lost` device events were missed (sequence gap); a status re-read follows */
    FC_EVENT_RESYNC_FAILED = 4 /**< the device came back but re-identification failed (rc says why) */
} fc_event_kind;

/** The clock mapping of a session (device µs -> host CLOCK_MONOTONIC µs, fitted from CLOCK_QUERY round trips,
 *  PROTOCOL.md §7); valid == 0 until the first sample. */
typedef struct fc_clock_estimate {
    int valid;
    size_t samples_used;             /**< samples in the fit */
    uint64_t dev_ref_us;             /**< device time the fit is centred on */
    uint64_t dev_min_us, dev_max_us; /**< span of the fitted samples' device times */
    double host_ref_us;              /**< host time at dev_ref_us */
    double rate;                     /**< host µs per device µs (1 + drift) */
    double best_rtt_us;              /**< shortest round trip among the fitted samples */
    double residual_us;              /**< largest |residual| of the fitted samples */
    double bound_us;                 /**< best_rtt/2 + residual: stated error of a mapped time within the span */
} fc_clock_estimate;

/** One event, as delivered by the queue and to callbacks. */
typedef struct fc_gantry_event {
    int kind;             /**< fc_event_kind */
    fcp_msg_t msg;        /**< the event message (FC_EVENT_DEVICE) or STATUS_RSP (FC_EVENT_RECONNECTED) */
    int64_t received_us;  /**< host CLOCK_MONOTONIC µs when the frame arrived */
    int has_time;         /**< 1 if the message carries a device time_us */
    uint64_t device_us;   /**< that device time */
    int time_mapped;      /**< 1 if device_us could be mapped to host time */
    int64_t host_us;      /**< device_us on host CLOCK_MONOTONIC µs (the clock estimate at receipt) */
    double host_bound_us; /**< stated error bound of host_us (see fc_clock_estimate) */
    uint32_t lost;        /**< FC_EVENT_LOST: number of events missed */
    int rc;               /**< FC_EVENT_RESYNC_FAILED: the failure */
} fc_gantry_event;

/** Event callback; runs on the handle's worker thread (see above). */
typedef void (*fc_gantry_event_cb)(const fc_gantry_event *ev, void *user);

/** Open parameters. Fill with fc_gantry_options_init, then change fields. New fields are only ever appended; a
 *  caller built against an older, smaller layout passes its own size and gets the defaults for the rest. */
typedef struct fc_gantry_options {
    size_t size;            /**< sizeof(fc_gantry_options) of the caller's headers, set by fc_gantry_options_init */
    const char *transport;  /**< "usb" (default), "socket:PATH", "sim", "sim:realtime" (fc_transport_open_spec) */
    const char *serial;     /**< open the controller with this serial (NULL/"": the first found) */
    int heartbeat_ms;       /**< keep-alive interval; 0 = none (default 250) */
    int watchdog_ms;        /**< device watchdog armed by each HEARTBEAT (0 = off); -1 (default) = send no
                                   HEARTBEAT and leave the device's watchdog as configured (CLOCK_QUERY keeps it fed) */
    int clock_sync_ms;      /**< interval of clock-sync queries (default 1000; 0 = only at open) */
    size_t event_queue_len; /**< capacity of the event queue (default 256); oldest dropped when full */
    int link_margin_ms;     /**< added to each request's table timeout before a retransmission (PROTOCOL.md §3);
                                   -1 (default): $FILTERCAM_LINK_MARGIN_MS if set, else the protocol's 20 ms for
                                   USB. Raise it only for slow emulated links (the umockdev bridge). */
    fc_gantry_event_cb on_event; /**< optional callback for every event (in addition to the queue) */
    void *user;                  /**< passed to on_event */
} fc_gantry_options;

/** The size of the first published layout of fc_gantry_options (through `user`): the smallest `size` accepted. */
#define FC_GANTRY_OPTIONS_SIZE_1_0 (offsetof(fc_gantry_options, user) + sizeof(void *))

/** Fill *o with the defaults listed above. */
FC_API void fc_gantry_options_init(fc_gantry_options *o);

/**
 * Open a session: open the transport named in o (NULL: defaults), IDENTIFY (version and capability
 * negotiation: a different protocol major fails with FC_ERR_VERSION and fc_gantry_last_error()->message names
 * both versions and what to do), seed the clock mapping, read the status, start heartbeats.
 * Errors: those of the transport open (FC_ERR_NO_DEVICE, FC_ERR_ACCESS, ...), FC_ERR_VERSION,
 * FC_ERR_TIMEOUT, FC_ERR_NO_MEMORY.
 */
FC_API fc_result fc_gantry_open(const fc_gantry_options *o, fc_gantry **out);

/** As fc_gantry_open, over a transport the caller opened; the handle takes ownership of t (closed on failure too). */
FC_API fc_result fc_gantry_open_transport(fc_transport *t, const fc_gantry_options *o, fc_gantry **out);

/** End the session: stop threads, close the transport, free everything. Pending calls must have returned. NULL ok. */
FC_API void fc_gantry_close(fc_gantry *g);

/** Details of the calling thread's most recent failed fc_gantry_* call (thread-local, never NULL). */
typedef struct fc_gantry_error {
    int rc;             /**< the result code returned */
    uint8_t request_id; /**< ERROR.request_id (rc > 0) */
    uint8_t state;      /**< ERROR.state: device state when it refused */
    uint8_t field;      /**< ERROR.field: index of the offending field, 255 = none */
    int32_t detail;     /**< ERROR.detail: violated limit, version, key ... */
    char message[320];  /**< one-line explanation (version mismatch: both versions and what to do) */
} fc_gantry_error;

/** The calling thread's last failure (rc == 0 before any). */
FC_API const fc_gantry_error *fc_gantry_last_error(void);

/* ------------------------------------------------------------------ session information */

/** The IDENTIFY_RSP of the current session (versions, capabilities, queue size, board uid). */
FC_API fc_result fc_gantry_identity(fc_gantry *g, fcp_identify_rsp_msg_t *out);

/** The transport's description and serial number (valid until close). */
FC_API const char *fc_gantry_describe(fc_gantry *g);
FC_API const char *fc_gantry_serial(fc_gantry *g);

/** The transport of the session (owned by the handle; e.g. for fc_transport_sim_handle). */
FC_API fc_transport *fc_gantry_transport(fc_gantry *g);

/** 1 while a session is established (not disconnected, re-identified after a replug). */
FC_API int fc_gantry_connected(fc_gantry *g);

/** Wait up to timeout_ms (< 0 forever) until connected. Returns 0, FC_ERR_TIMEOUT, or FC_ERR_VERSION /
 *  the resynchronisation error if the device came back but could not be used. */
FC_API fc_result fc_gantry_wait_connected(fc_gantry *g, int timeout_ms);

/** The current clock mapping (device µs -> host CLOCK_MONOTONIC µs). */
FC_API fc_clock_estimate fc_gantry_clock(fc_gantry *g);

/** Map a device time to host CLOCK_MONOTONIC µs with its error bound; FC_ERR_AGAIN before any sample. */
FC_API fc_result fc_gantry_device_to_host(fc_gantry *g, uint64_t device_us, int64_t *host_us, double *bound_us);

/** The inverse: a host CLOCK_MONOTONIC µs on the device clock with its error bound; FC_ERR_AGAIN before any sample
 *  or for an instant before the device clock's zero. */
FC_API fc_result fc_gantry_host_to_device(fc_gantry *g, int64_t host_us, uint64_t *device_us, double *bound_us);

/** Change the keep-alive: interval_ms (0 stops heartbeats, so a device watchdog will expire), watchdog_ms as in
 *  fc_gantry_options. Sends one HEARTBEAT at once when watchdog_ms >= 0. */
FC_API fc_result fc_gantry_set_heartbeat(fc_gantry *g, int interval_ms, int watchdog_ms);

/** Client statistics. */
typedef struct fc_gantry_stats {
    uint64_t requests, retransmissions, timeouts, responses_dup, frames_bad, events, events_lost, events_dropped;
    uint64_t disconnects, reconnects, heartbeats;
} fc_gantry_stats;

/** A copy of the statistics. */
FC_API void fc_gantry_get_stats(fc_gantry *g, fc_gantry_stats *out);

/* ------------------------------------------------------------------ requests, one call per command */

/**
 * Send any request and wait for its response (generic form of the typed calls below). req->id selects the
 * command; req->seq is assigned. *rsp (may be NULL) receives the response: the table's reply message, or ERROR
 * when the result is > 0. Blocks for at most the protocol's retransmission budget of that command.
 */
FC_API fc_result fc_gantry_request(fc_gantry *g, fcp_msg_t *req, fcp_msg_t *rsp);

/** IDENTIFY again (also re-checks the version); *out may be NULL. */
FC_API fc_result fc_gantry_identify(fc_gantry *g, fcp_identify_rsp_msg_t *out);
/** GET_STATUS: state, fault, homed/moving masks, switches, positions (µm), device time. */
FC_API fc_result fc_gantry_get_status(fc_gantry *g, fcp_status_rsp_msg_t *out);
/** CONFIGURE_AXIS: the mechanics of one axis (RAM; CONFIG_SAVE persists). ack may be NULL (so for all below). */
FC_API fc_result fc_gantry_configure_axis(fc_gantry *g, const fcp_configure_axis_msg_t *cfg, fcp_ack_msg_t *ack);
/** HOME the axes in axis_mask; completion arrives as HOMED events and STATE_CHANGED (see fc_gantry_wait_state). */
FC_API fc_result fc_gantry_home(fc_gantry *g, uint8_t axis_mask, fcp_ack_msg_t *ack);
/** MOVE (absolute, µm); completion arrives as MOVE_DONE with the move_id (see fc_gantry_wait_move). */
FC_API fc_result fc_gantry_move(fc_gantry *g, const fcp_move_msg_t *move, fcp_move_queued_msg_t *out);
/** STOP: decelerate, flush the queue; positions stay valid. */
FC_API fc_result fc_gantry_stop(fc_gantry *g, fcp_ack_msg_t *ack);
/** ESTOP: immediate stop, outputs off, positions invalid. */
FC_API fc_result fc_gantry_estop(fc_gantry *g, fcp_ack_msg_t *ack);
/** CLEAR_FAULT: leave FAULT/ESTOP for UNHOMED once the cause is gone (else FCP_ERR_CAUSE_PERSISTS). */
FC_API fc_result fc_gantry_clear_fault(fc_gantry *g, fcp_ack_msg_t *ack);
/** TRIGGER: count pulses of width_us, interval_us apart; TRIGGER_FIRED events report each edge. */
FC_API fc_result fc_gantry_trigger(fc_gantry *g, uint32_t width_us, uint16_t count, uint32_t interval_us,
                                   fcp_ack_msg_t *ack);
/** SET_AUX: outputs = (outputs & ~mask) | (value & mask); *out (may be NULL) gets the levels now. */
FC_API fc_result fc_gantry_set_aux(fc_gantry *g, uint8_t mask, uint8_t value, fcp_aux_state_msg_t *out);
/** GET_AUX: auxiliary outputs and inputs. */
FC_API fc_result fc_gantry_get_aux(fc_gantry *g, fcp_aux_state_msg_t *out);
/** HEARTBEAT with a watchdog timeout (0 = off); normally sent by the I/O thread (fc_gantry_set_heartbeat). */
FC_API fc_result fc_gantry_heartbeat(fc_gantry *g, uint16_t timeout_ms, fcp_ack_msg_t *ack);
/** CONFIG_READ one key (fcproto/config.def or FCP_CFG_AXIS) into *value. */
FC_API fc_result fc_gantry_config_read(fc_gantry *g, uint16_t key, int32_t *value);
/** CONFIG_WRITE one key (RAM); *in_effect (may be NULL) gets the value the device now uses. */
FC_API fc_result fc_gantry_config_write(fc_gantry *g, uint16_t key, int32_t value, int32_t *in_effect);
/** CONFIG_SAVE: persist the RAM configuration to flash (slow: up to 2 s). */
FC_API fc_result fc_gantry_config_save(fc_gantry *g, fcp_ack_msg_t *ack);
/** CLOCK_QUERY: the device clock (µs since boot); also adds a clock-sync sample. */
FC_API fc_result fc_gantry_clock_query(fc_gantry *g, uint64_t *device_us);
/** REBOOT the controller (the session ends with a disconnect; the client reconnects). */
FC_API fc_result fc_gantry_reboot(fc_gantry *g, fcp_ack_msg_t *ack);
/** DETACH into the DFU bootloader (the session ends; the device re-enumerates as a DFU device). */
FC_API fc_result fc_gantry_detach(fc_gantry *g, fcp_ack_msg_t *ack);

/* ------------------------------------------------------------------ events and waits */

/** Take the oldest queued event, waiting up to timeout_ms (< 0 forever, 0 poll). Returns 0, FC_ERR_AGAIN on
 *  timeout, FC_ERR_INTERRUPTED after fc_gantry_interrupt, FC_ERR_CLOSED when closing. */
FC_API fc_result fc_gantry_next_event(fc_gantry *g, fc_gantry_event *ev, int timeout_ms);

/** Set or clear (cb NULL) the event callback. Takes effect for the next event. */
FC_API void fc_gantry_set_callback(fc_gantry *g, fc_gantry_event_cb cb, void *user);

/**
 * Wait until the device state (as last reported by ACK, ERROR, STATUS_RSP or STATE_CHANGED) is in state_mask
 * (FCP_SB_* bits), up to timeout_ms. *state (may be NULL) gets the state. Independent of the event queue.
 * Returns 0, FC_ERR_AGAIN (timeout), FC_ERR_INTERRUPTED, FC_ERR_DISCONNECTED.
 */
FC_API fc_result fc_gantry_wait_state(fc_gantry *g, unsigned state_mask, int timeout_ms, uint8_t *state);

/**
 * Wait for the MOVE_DONE of move_id (the client remembers the last 32 MOVE_DONEs, so a move that already ended
 * is found), up to timeout_ms; *out (may be NULL) gets the event. Independent of the event queue.
 * Returns 0, FC_ERR_AGAIN (timeout), FC_ERR_INTERRUPTED, FC_ERR_DISCONNECTED.
 */
FC_API fc_result fc_gantry_wait_move(fc_gantry *g, uint16_t move_id, int timeout_ms, fcp_move_done_msg_t *out);

/** Make current waits (next_event, wait_state, wait_move, wait_connected) return FC_ERR_INTERRUPTED. */
FC_API void fc_gantry_interrupt(fc_gantry *g);

#ifdef __cplusplus
}
#endif
#endif

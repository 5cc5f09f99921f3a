// SPDX-License-Identifier: MIT
// filtercam._core bindings of the device layer: device listing, the protocol tables, and the gantry session.
#include <nanobind/nanobind.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>

#include <cstring>
#include <optional>
#include <string>

#include "bindings.hpp"
#include "record.hpp"
#include "result.hpp"

extern "C" {
#include "fcproto/fcproto.h"
#include "fcsim/sim.h"
#include "filtercam/gantry.h"
#include "filtercam/safety.h"
#include "filtercam/transport_sim.h"
}

namespace
{

// Raise the Python exception for a failed call, with the handle's last-error details.
[[noreturn]] void raise_rc(int rc)
{
    const fc_gantry_error *e = fc_gantry_last_error();
    nb::dict info;
    info["message"] = e->rc == rc && e->message[0] ? std::string(e->message) : std::string(fc_result_message(rc));
    if (rc > 0) {
        const fcp_msg_info_t *ri = fcp_msg_info(e->request_id);
        info["request"] = ri ? ri->name : "";
        info["state"] = fcp_state_name(static_cast<fcp_state_t>(e->state));
        info["field"] = ri && e->field < ri->field_count ? nb::object(nb::str(ri->fields[e->field].name)) : nb::none();
        info["detail"] = e->detail;
    }
    fc_bind::raise_result(rc, info);
}

void check(int rc)
{
    if (rc != FC_OK) {
        raise_rc(rc);
    }
}

// A message as a dict of its fields (arrays as lists), by the table's metadata.
nb::dict msg_to_dict(const fcp_msg_t &m)
{
    nb::dict d;
    const fcp_msg_info_t *mi = fcp_msg_info(m.id);
    if (!mi) {
        return d;
    }
    uint8_t payload[FCP_MAX_PAYLOAD];
    size_t len = 0;
    if (fcp_msg_pack(&m, payload, sizeof payload, &len, nullptr) != FCP_ERR_OK) {
        return d;
    }
    d["name"] = mi->name;
    d["seq"] = m.seq;
    for (unsigned f = 0; f < mi->field_count; f++) {
        const fcp_field_info_t &fi = mi->fields[f];
        auto value = [&](unsigned e) -> nb::object {
            uint64_t v = fcp_field_get(payload, mi, f, e);
            if (fcp_type_signed(fi.type)) {
                return nb::int_(static_cast<int64_t>(v));
            }
            return nb::int_(v);
        };
        if (fi.count == 1) {
            d[fi.name] = value(0);
        } else {
            nb::list l;
            for (unsigned e = 0; e < fi.count; e++) {
                l.append(value(e));
            }
            d[fi.name] = l;
        }
    }
    return d;
}

const fcp_msg_info_t *request_info(const std::string &name)
{
    for (size_t i = 0; i < fcp_msg_info_count(); i++) {
        const fcp_msg_info_t *mi = fcp_msg_info_at(i);
        if (mi->dir == FCP_DIR_REQUEST && name == mi->lname) {
            return mi;
        }
    }
    return nullptr;
}

// Build a request from keyword fields; missing fields are 0, unknown ones are an error.
fcp_msg_t dict_to_request(const fcp_msg_info_t *mi, const nb::dict &fields)
{
    uint8_t payload[FCP_MAX_PAYLOAD] = {0};
    for (auto [k, v] : fields) {
        std::string key = nb::cast<std::string>(k);
        unsigned f = 0;
        while (f < mi->field_count && key != mi->fields[f].name) {
            f++;
        }
        if (f == mi->field_count) {
            throw nb::value_error(("unknown field '" + key + "' of " + mi->name).c_str());
        }
        const fcp_field_info_t &fi = mi->fields[f];
        // Checked here, before the value is narrowed to the wire type: a float, a bool or an integer beyond the
        // field's range (4294967296 would wrap to 0 in a uint32 field) is refused with the range and the unit.
        auto put = [&](unsigned e, nb::handle x) {
            int overflow = 0;
            long long iv =
                PyLong_Check(x.ptr()) && !PyBool_Check(x.ptr()) ? PyLong_AsLongLongAndOverflow(x.ptr(), &overflow) : 0;
            bool integer = PyLong_Check(x.ptr()) && !PyBool_Check(x.ptr());
            bool in_range = integer && overflow == 0 && iv >= fi.min && (iv < 0 || static_cast<uint64_t>(iv) <= fi.max);
            if (!in_range) {
                nb::dict info;
                info["message"] = std::string(mi->name) + "." + key + " must be " + (integer ? "" : "an integer ") +
                                  "in " + std::to_string(fi.min) + " … " + std::to_string(fi.max) + " " + fi.unit +
                                  ", got " + nb::cast<std::string>(nb::repr(x));
                fc_bind::raise_result(FC_ERR_INVALID_ARGUMENT, info);
            }
            fcp_field_set(payload, mi, f, e, static_cast<uint64_t>(iv));
        };
        if (fi.count == 1) {
            put(0, v);
        } else {
            if (!PySequence_Check(v.ptr()) || PyUnicode_Check(v.ptr())) {
                nb::dict info;
                info["message"] =
                    std::string(mi->name) + "." + key + " needs a list of " + std::to_string(fi.count) + " integers";
                fc_bind::raise_result(FC_ERR_INVALID_ARGUMENT, info);
            }
            nb::sequence seq = nb::borrow<nb::sequence>(v);
            if (nb::len(seq) != fi.count) {
                throw nb::value_error((key + " needs " + std::to_string(fi.count) + " values").c_str());
            }
            for (unsigned e = 0; e < fi.count; e++) {
                put(e, seq[e]);
            }
        }
    }
    fcp_msg_t m;
    fcp_msg_init(&m, mi->id, 0);
    fcp_diag_t diag;
    fcp_err_t e = fcp_msg_unpack(mi->id, payload, mi->payload_len, &m, &diag);
    if (e != FCP_ERR_OK) {
        std::string field = diag.field < mi->field_count ? mi->fields[diag.field].name : "?";
        nb::dict info;
        info["message"] =
            std::string(mi->name) + ": field " + field + " out of range (limit " + std::to_string(diag.detail) + ")";
        info["request"] = mi->name;
        info["state"] = "";
        info["field"] = field;
        info["detail"] = diag.detail;
        fc_bind::raise_result(static_cast<int>(e), info);
    }
    return m;
}

// The safety channel's two calls, shared by SafetyHandle and the in-process GantryHandle.
void safety_send(fc_safety *s, const std::string &what)
{
    uint8_t id = what == "stop" ? FCP_MSG_STOP : what == "estop" ? FCP_MSG_ESTOP : 0;
    if (!id) {
        throw nb::value_error("the safety channel sends 'stop' or 'estop'");
    }
    fc_result rc;
    {
        nb::gil_scoped_release unlocked;
        rc = fc_safety_send(s, id);
    }
    fc_bind::check(rc, what == "stop" ? "STOP over the safety channel" : "ESTOP over the safety channel");
}

nb::dict safety_status(fc_safety *s)
{
    fcp_msg_t m;
    fcp_msg_init(&m, FCP_MSG_STATUS_RSP, 0);
    fc_result rc;
    {
        nb::gil_scoped_release unlocked;
        rc = fc_safety_status(s, &m.u.status_rsp);
    }
    fc_bind::check(rc, "status over the safety channel");
    return msg_to_dict(m);
}

// A safety channel of its own (usb, socket:PATH): no claim, so it works while another program holds the controller.
class SafetyHandle
{
  public:
    SafetyHandle(const std::string &spec, const std::optional<std::string> &serial)
    {
        fc_result rc;
        {
            nb::gil_scoped_release unlocked;
            rc = fc_safety_open(spec.c_str(), serial ? serial->c_str() : nullptr, &s_);
        }
        fc_bind::check(rc, ("safety channel to " + spec).c_str());
    }
    ~SafetyHandle()
    {
        close();
    }
    void close()
    {
        fc_safety_close(s_);
        s_ = nullptr;
    }
    fc_safety *get()
    {
        if (!s_) {
            throw nb::value_error("the safety channel is closed");
        }
        return s_;
    }

  private:
    fc_safety *s_ = nullptr;
};

const char *kind_name(int kind)
{
    switch (kind) {
    case FC_EVENT_DEVICE:
        return "device";
    case FC_EVENT_DISCONNECTED:
        return "disconnected";
    case FC_EVENT_RECONNECTED:
        return "reconnected";
    case FC_EVENT_LOST:
        return "lost";
    default:
        return "resync_failed";
    }
}

nb::dict event_to_dict(const fc_gantry_event &ev)
{
    bool has_message = ev.kind == FC_EVENT_DEVICE || ev.kind == FC_EVENT_RECONNECTED;
    return fc_bind::record({{"kind", kind_name(ev.kind)},
                            {"message", has_message ? nb::object(msg_to_dict(ev.msg)) : nb::none()},
                            {"received_us", ev.received_us},
                            {"device_us", fc_bind::known(ev.has_time, ev.device_us)},
                            {"host_us", fc_bind::known(ev.time_mapped, ev.host_us)},
                            {"host_bound_us", fc_bind::known(ev.time_mapped, ev.host_bound_us)},
                            {"lost", ev.lost},
                            {"rc", ev.rc}});
}

// One session; the Python class filtercam.Gantry wraps it.
class GantryHandle
{
  public:
    GantryHandle(const std::string &transport, const std::optional<std::string> &serial, int heartbeat_ms,
                 int watchdog_ms, int clock_sync_ms, size_t queue_len)
    {
        fc_gantry_options o;
        fc_gantry_options_init(&o);
        o.transport = transport.c_str();
        o.serial = serial ? serial->c_str() : nullptr;
        o.heartbeat_ms = heartbeat_ms;
        o.watchdog_ms = watchdog_ms;
        o.clock_sync_ms = clock_sync_ms;
        o.event_queue_len = queue_len;
        int rc;
        {
            nb::gil_scoped_release unlocked;
            fc_transport *t = nullptr;
            if (transport.rfind("sim", 0) == 0 && fc_transport_open_spec(o.transport, o.serial, &t) == FC_OK) {
                sim_ = fc_transport_sim_handle(t); // the in-process simulator, owned by t: its safety channel
                rc = fc_gantry_open_transport(t, &o, &g_);
            } else {
                rc = fc_gantry_open(&o, &g_);
            }
        }
        check(rc);
    }
    ~GantryHandle()
    {
        close();
    }

    // The safety channel of an in-process simulator (the second client of a private simulator lives here).
    bool has_sim() const
    {
        return sim_ != nullptr;
    }

    // In-process simulator: a fault plan in fcsim_inject_spec's syntax ("unplug", "power-loss", ...), applied now.
    void sim_inject(const std::string &spec)
    {
        get();
        if (!sim_) {
            throw nb::value_error("faults are injected here only into an in-process simulator (transport 'sim')");
        }
        char err[160] = "";
        if (fcsim_inject_spec(sim_, spec.c_str(), err, sizeof err) != FC_OK) {
            throw nb::value_error(err);
        }
    }

    fc_safety *sim_safety()
    {
        get();
        if (!sim_) {
            throw nb::value_error("only an in-process simulator has its safety channel on the session handle");
        }
        if (!safety_) {
            check(fc_safety_open_sim(sim_, &safety_));
        }
        return safety_;
    }

    void close()
    {
        if (!g_) {
            return;
        }
        fc_gantry *g = g_;
        g_ = nullptr;
        fc_safety_close(safety_); // before the simulator it talks to goes with the session
        safety_ = nullptr;
        sim_ = nullptr;
        {
            nb::gil_scoped_release unlocked; // the worker may be inside a Python callback waiting for the GIL
            fc_gantry_close(g);
        }
        delete callback_; // the worker has been joined: nobody uses it any more
        callback_ = nullptr;
    }

    fc_gantry *get()
    {
        if (!g_) {
            throw nb::value_error("the gantry session is closed");
        }
        return g_;
    }

    nb::dict request(const std::string &name, const nb::dict &fields)
    {
        const fcp_msg_info_t *mi = request_info(name);
        if (!mi) {
            throw nb::value_error(("unknown command '" + name + "'").c_str());
        }
        fcp_msg_t req = dict_to_request(mi, fields), rsp;
        fc_gantry *g = get();
        int rc;
        {
            nb::gil_scoped_release unlocked;
            rc = fc_gantry_request(g, &req, &rsp);
        }
        check(rc);
        return msg_to_dict(rsp);
    }

    std::optional<nb::dict> next_event(int timeout_ms)
    {
        fc_gantry *g = get();
        fc_gantry_event ev;
        int rc;
        {
            nb::gil_scoped_release unlocked;
            rc = fc_gantry_next_event(g, &ev, timeout_ms);
        }
        if (rc == FC_ERR_AGAIN || rc == FC_ERR_INTERRUPTED) {
            return std::nullopt;
        }
        check(rc);
        return event_to_dict(ev);
    }

    // True when reached; False on timeout (a slice of a longer wait).
    bool wait_state(unsigned mask, int timeout_ms)
    {
        fc_gantry *g = get();
        int rc;
        {
            nb::gil_scoped_release unlocked;
            rc = fc_gantry_wait_state(g, mask, timeout_ms, nullptr);
        }
        if (rc == FC_ERR_AGAIN || rc == FC_ERR_INTERRUPTED) {
            return false;
        }
        check(rc);
        return true;
    }

    std::optional<nb::dict> wait_move(uint16_t move_id, int timeout_ms)
    {
        fc_gantry *g = get();
        fcp_move_done_msg_t d;
        int rc;
        {
            nb::gil_scoped_release unlocked;
            rc = fc_gantry_wait_move(g, move_id, timeout_ms, &d);
        }
        if (rc == FC_ERR_AGAIN || rc == FC_ERR_INTERRUPTED) {
            return std::nullopt;
        }
        check(rc);
        fcp_msg_t m;
        fcp_msg_init(&m, FCP_MSG_MOVE_DONE, 0);
        m.u.move_done = d;
        return msg_to_dict(m);
    }

    bool wait_connected(int timeout_ms)
    {
        fc_gantry *g = get();
        int rc;
        {
            nb::gil_scoped_release unlocked;
            rc = fc_gantry_wait_connected(g, timeout_ms);
        }
        if (rc == FC_ERR_TIMEOUT || rc == FC_ERR_INTERRUPTED) {
            return false;
        }
        check(rc);
        return true;
    }

    // The C side always gets the same holder; which callable it holds changes under the GIL, so a worker that
    // already picked up the old pointer still finds a live object.
    void set_callback(nb::object cb)
    {
        fc_gantry *g = get();
        if (!callback_) {
            callback_ = new nb::object(nb::none());
        }
        *callback_ = cb;
        nb::gil_scoped_release unlocked;
        fc_gantry_set_callback(g, cb.is_none() ? nullptr : &GantryHandle::trampoline, callback_);
    }

    nb::dict identity()
    {
        fcp_msg_t m;
        fcp_msg_init(&m, FCP_MSG_IDENTIFY_RSP, 0);
        check(fc_gantry_identity(get(), &m.u.identify_rsp));
        return msg_to_dict(m);
    }

    nb::dict clock()
    {
        fc_clock_estimate e = fc_gantry_clock(get());
        return fc_bind::record({{"valid", e.valid != 0},
                                {"samples_used", e.samples_used},
                                {"dev_ref_us", e.dev_ref_us},
                                {"host_ref_us", e.host_ref_us},
                                {"rate", e.rate},
                                {"best_rtt_us", e.best_rtt_us},
                                {"residual_us", e.residual_us},
                                {"bound_us", e.bound_us}});
    }

    nb::dict stats()
    {
        fc_gantry_stats s;
        fc_gantry_get_stats(get(), &s);
        return fc_bind::record({{"requests", s.requests},
                                {"retransmissions", s.retransmissions},
                                {"timeouts", s.timeouts},
                                {"responses_dup", s.responses_dup},
                                {"frames_bad", s.frames_bad},
                                {"events", s.events},
                                {"events_lost", s.events_lost},
                                {"events_dropped", s.events_dropped},
                                {"disconnects", s.disconnects},
                                {"reconnects", s.reconnects},
                                {"heartbeats", s.heartbeats}});
    }

  private:
    struct fcsim *sim_ = nullptr;
    fc_safety *safety_ = nullptr;
    static void trampoline(const fc_gantry_event *ev, void *user)
    {
        nb::gil_scoped_acquire locked;
        nb::object cb = *static_cast<nb::object *>(user);
        if (cb.is_none()) {
            return;
        }
        try {
            cb(event_to_dict(*ev));
        } catch (nb::python_error &e) {
            e.discard_as_unraisable("filtercam gantry event callback");
        }
    }

    fc_gantry *g_ = nullptr;
    nb::object *callback_ = nullptr;
};

} // namespace

void bind_gantry(nb::module_ &m)
{
    // transport="sim" / "sim:realtime": the in-process simulator, which the extension links (filtercam_sim)
    fc_bind::check(fc_transport_sim_register(), "register the in-process simulator transport");
    m.def(
        "protocol_errors",
        [] {
            nb::list l;
            for (int c = 0; c < FCP_ERR_COUNT_; c++) {
                fcp_err_t e = static_cast<fcp_err_t>(c);
                l.append(nb::make_tuple(c, fcp_err_name(e), fcp_err_meaning(e), fcp_err_remedy(e), fcp_err_on_wire(e)));
            }
            return l;
        },
        "Protocol error table: (code, name, meaning, remedy, sent_on_wire) per code.");
    m.def(
        "protocol_faults",
        [] {
            nb::list l;
            for (int c = 0; c < FCP_FAULT_COUNT_; c++) {
                fcp_fault_t f = static_cast<fcp_fault_t>(c);
                l.append(nb::make_tuple(c, fcp_fault_name(f), fcp_fault_meaning(f), fcp_fault_remedy(f)));
            }
            return l;
        },
        "Protocol fault table: (code, name, meaning, remedy) per code.");
    m.def(
        "protocol_states",
        [] {
            nb::list l;
            for (int c = 0; c < FCP_STATE_COUNT_; c++) {
                l.append(nb::make_tuple(c, fcp_state_name(static_cast<fcp_state_t>(c)),
                                        fcp_state_doc(static_cast<fcp_state_t>(c))));
            }
            return l;
        },
        "Device states: (value, name, description).");
    m.def(
        "capability_names",
        [] {
            nb::list l;
#define FCP_BIT(group, v, NAME, doc)                                                                                   \
    if (std::strcmp(#group, "CAP") == 0)                                                                               \
        l.append(nb::make_tuple(v, #NAME));
#define FCP_ENUM(group, v, NAME, doc)
#include "fcproto/bits.def"
#undef FCP_BIT
#undef FCP_ENUM
            return l;
        },
        "Capability bits of IDENTIFY_RSP: (bit index, name).");
    m.def(
        "protocol_version", [] { return nb::make_tuple(FCP_PROTO_MAJOR, FCP_PROTO_MINOR); },
        "The protocol version this library speaks (major, minor).");
    m.def(
        "config_key_info",
        [](unsigned key) -> std::optional<nb::dict> {
            fcp_cfg_info_t ci;
            if (key > 0xFFFF || !fcp_cfg_lookup(static_cast<uint16_t>(key), &ci)) {
                return std::nullopt;
            }
            nb::dict d;
            d["key"] = ci.key;
            d["name"] = ci.name;
            d["unit"] = ci.unit;
            d["min"] = ci.min;
            d["max"] = ci.max;
            d["default"] = ci.def;
            d["doc"] = ci.doc;
            return d;
        },
        "Metadata of a configuration key (device keys and FCP_CFG_AXIS keys), or None.");
    m.def(
        "device_list",
        [] {
            fc_device_info buf[32];
            size_t n = 0;
            int rc;
            {
                nb::gil_scoped_release unlocked;
                rc = fc_device_list(buf, 32, &n);
            }
            check(rc);
            nb::list l;
            for (size_t i = 0; i < n && i < 32; i++) {
                nb::dict d;
                d["vid"] = buf[i].vid;
                d["pid"] = buf[i].pid;
                d["bus"] = buf[i].bus;
                d["address"] = buf[i].address;
                d["serial"] = buf[i].serial;
                d["product"] = buf[i].product;
                d["access"] = buf[i].access;
                l.append(d);
            }
            return l;
        },
        "The filtercam controllers on the USB bus (dicts; access != 0 names why one cannot be opened).");

    nb::class_<GantryHandle>(m, "GantryHandle", "One session with a gantry controller (use filtercam.Gantry).")
        .def(nb::init<const std::string &, const std::optional<std::string> &, int, int, int, size_t>(),
             nb::arg("transport"), nb::arg("serial").none(), nb::arg("heartbeat_ms"), nb::arg("watchdog_ms"),
             nb::arg("clock_sync_ms"), nb::arg("queue_len"))
        .def("close", &GantryHandle::close, "End the session.")
        .def("request", &GantryHandle::request, nb::arg("name"), nb::arg("fields"),
             "Send a request by its table name with its fields; returns the response as a dict.")
        .def("next_event", &GantryHandle::next_event, nb::arg("timeout_ms"), "The next event dict, or None.")
        .def("wait_state", &GantryHandle::wait_state, nb::arg("mask"), nb::arg("timeout_ms"))
        .def("wait_move", &GantryHandle::wait_move, nb::arg("move_id"), nb::arg("timeout_ms"))
        .def("wait_connected", &GantryHandle::wait_connected, nb::arg("timeout_ms"))
        .def("interrupt", [](GantryHandle &h) { fc_gantry_interrupt(h.get()); })
        .def("set_callback", &GantryHandle::set_callback, nb::arg("callback").none())
        .def(
            "set_heartbeat",
            [](GantryHandle &h, int interval_ms, int watchdog_ms) {
                check(fc_gantry_set_heartbeat(h.get(), interval_ms, watchdog_ms));
            },
            nb::arg("interval_ms"), nb::arg("watchdog_ms"))
        .def("identity", &GantryHandle::identity)
        .def("clock", &GantryHandle::clock)
        .def("stats", &GantryHandle::stats)
        .def(
            "device_to_host",
            [](GantryHandle &h, uint64_t dev) -> std::optional<nb::tuple> {
                int64_t host;
                double bound;
                if (fc_gantry_device_to_host(h.get(), dev, &host, &bound) != FC_OK) {
                    return std::nullopt;
                }
                return nb::make_tuple(host, bound);
            },
            nb::arg("device_us"))
        .def_prop_ro("connected", [](GantryHandle &h) { return fc_gantry_connected(h.get()) != 0; })
        .def_prop_ro("describe", [](GantryHandle &h) { return std::string(fc_gantry_describe(h.get())); })
        .def_prop_ro("serial", [](GantryHandle &h) { return std::string(fc_gantry_serial(h.get())); })
        .def_prop_ro("in_process",
                     [](GantryHandle &h) {
                         h.get();
                         return h.has_sim();
                     })
        .def_prop_ro(
            "address", [](GantryHandle &h) { return reinterpret_cast<uintptr_t>(h.get()); },
            "The session's fc_gantry* (for CameraHandle.attach_controller).")
        .def("sim_inject", &GantryHandle::sim_inject, nb::arg("spec"),
             "In-process simulator: apply a fault plan now (fcsim_inject_spec: 'unplug', 'power-loss', ...).")
        .def(
            "safety_send", [](GantryHandle &h, const std::string &what) { safety_send(h.sim_safety(), what); },
            nb::arg("what"), "In-process simulator: 'stop' or 'estop' over its safety channel.")
        .def(
            "safety_status", [](GantryHandle &h) { return safety_status(h.sim_safety()); },
            "In-process simulator: the status over its safety channel.");

    nb::class_<SafetyHandle>(m, "SafetyHandle",
                             "The safety channel to a controller (PROTOCOL.md 1.2): STOP, ESTOP, status; no claim.")
        .def(nb::init<const std::string &, const std::optional<std::string> &>(), nb::arg("spec"),
             nb::arg("serial").none())
        .def("close", &SafetyHandle::close)
        .def(
            "send", [](SafetyHandle &h, const std::string &what) { safety_send(h.get(), what); }, nb::arg("what"))
        .def("status", [](SafetyHandle &h) { return safety_status(h.get()); })
        .def_prop_ro("serial", [](SafetyHandle &h) { return std::string(fc_safety_serial(h.get())); })
        .def_prop_ro("describe", [](SafetyHandle &h) { return std::string(fc_safety_describe(h.get())); });
}

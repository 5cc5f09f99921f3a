// SPDX-License-Identifier: MIT
// filtercam._core bindings of the protocol codec fcproto (protocol/include/fcproto): encode/decode through the C
// codec, the stream decoder, metadata, code texts, version check and the USB descriptor tables.
// Codec verdicts are returned as codes; filtercam.protocol turns them into exceptions.
#include <nanobind/nanobind.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include <cstdint>
#include <string>
#include <tuple>
#include <vector>

#include "bindings.hpp"

extern "C" {
#include "fcproto/fcproto.h"
}

using namespace nb::literals;

namespace
{

// (error code, field index or 255, detail)
using Verdict = std::tuple<int, int, int64_t>;

nb::bytes to_bytes(const uint8_t *p, size_t n)
{
    return nb::bytes(reinterpret_cast<const char *>(p), n);
}

const uint8_t *bytes_ptr(const nb::bytes &b)
{
    return reinterpret_cast<const uint8_t *>(b.c_str());
}

// Flatten the fields of a packed payload into Python ints in table order (arrays expanded).
nb::list payload_values(const fcp_msg_info_t *mi, const uint8_t *payload)
{
    nb::list out;
    for (unsigned i = 0; i < mi->field_count; ++i) {
        for (unsigned k = 0; k < mi->fields[i].count; ++k) {
            uint64_t v = fcp_field_get(payload, mi, i, k);
            if (fcp_type_signed(mi->fields[i].type)) {
                out.append(nb::int_(static_cast<int64_t>(v)));
            } else {
                out.append(nb::int_(v));
            }
        }
    }
    return out;
}

size_t value_count(const fcp_msg_info_t *mi)
{
    size_t n = 0;
    for (unsigned i = 0; i < mi->field_count; ++i) {
        n += mi->fields[i].count;
    }
    return n;
}

// Encode message `id` from flattened field values through fcp_msg_unpack (checks) and fcp_msg_encode.
std::tuple<int, int, int64_t, nb::bytes> encode(int id, int seq, const nb::list &values)
{
    const fcp_msg_info_t *mi = (id >= 0 && id <= 255) ? fcp_msg_info(static_cast<uint8_t>(id)) : nullptr;
    if (!mi) {
        return {FCP_ERR_UNKNOWN_ID, FCP_NONE_U8, 0, nb::bytes("", 0)};
    }
    if (seq < 0 || seq > 0xFFFF) {
        throw nb::value_error("seq must be in 0..65535");
    }
    if (values.size() != value_count(mi)) {
        throw nb::value_error("wrong number of field values for this message");
    }
    uint8_t payload[FCP_MAX_PAYLOAD] = {0};
    size_t vi = 0;
    for (unsigned i = 0; i < mi->field_count; ++i) {
        for (unsigned k = 0; k < mi->fields[i].count; ++k, ++vi) {
            const fcp_field_info_t &f = mi->fields[i];
            nb::handle v = values[vi];
            bool ok = false;
            if (fcp_type_signed(f.type)) {
                int64_t s = 0;
                ok = nb::try_cast<int64_t>(v, s, false) && s >= f.min && (s < 0 || static_cast<uint64_t>(s) <= f.max);
                if (ok) {
                    fcp_field_set(payload, mi, i, k, static_cast<uint64_t>(s));
                }
            } else {
                uint64_t u = 0;
                ok = nb::try_cast<uint64_t>(v, u, false) && u <= f.max &&
                     (f.min <= 0 || u >= static_cast<uint64_t>(f.min));
                if (ok) {
                    fcp_field_set(payload, mi, i, k, u);
                }
            }
            if (!ok) {
                return {FCP_ERR_BAD_VALUE, static_cast<int>(i), 0, nb::bytes("", 0)};
            }
        }
    }
    fcp_msg_t m;
    fcp_diag_t d;
    m.seq = static_cast<uint16_t>(seq);
    fcp_err_t e = fcp_msg_unpack(mi->id, payload, mi->payload_len, &m, &d);
    if (e != FCP_ERR_OK) {
        return {e, d.field, d.detail, nb::bytes("", 0)};
    }
    m.seq = static_cast<uint16_t>(seq);
    uint8_t frame[FCP_MAX_FRAME];
    size_t n = 0;
    e = fcp_msg_encode(&m, frame, sizeof frame, &n, &d);
    return {e, d.field, d.detail, to_bytes(frame, e == FCP_ERR_OK ? n : 0)};
}

// Decode one frame at the start of data: (err, field, detail, consumed, id, seq, values).
std::tuple<int, int, int64_t, size_t, int, int, nb::list> decode(const nb::bytes &data)
{
    fcp_msg_t m;
    fcp_diag_t d = {FCP_NONE_U8, 0};
    size_t used = 0;
    fcp_err_t e = fcp_msg_decode(bytes_ptr(data), data.size(), &m, &used, &d);
    int id = data.size() > 4 ? bytes_ptr(data)[4] : -1, seq = -1;
    nb::list values;
    if (e == FCP_ERR_OK) {
        uint8_t payload[FCP_MAX_PAYLOAD];
        size_t n = 0;
        const fcp_msg_info_t *mi = fcp_msg_info(m.id);
        if (fcp_msg_pack(&m, payload, sizeof payload, &n, nullptr) != FCP_ERR_OK) {
            e = FCP_ERR_INTERNAL;
        } else {
            values = payload_values(mi, payload);
        }
        id = m.id;
        seq = m.seq;
    }
    return {e, d.field, d.detail, used, id, seq, values};
}

// The streaming decoder, owning its C state.
class Stream
{
  public:
    Stream()
    {
        fcp_stream_init(&s_);
    }

    // Feed bytes; returns the verdicts in order: (err, id, seq, payload) — id/seq/payload only for OK.
    std::vector<std::tuple<int, int, int, nb::bytes>> feed(const nb::bytes &data)
    {
        std::vector<std::tuple<int, int, int, nb::bytes>> out;
        const uint8_t *p = bytes_ptr(data);
        size_t left = data.size();
        fcp_err_t e;
        do {
            size_t used = 0;
            fcp_frame_t f;
            e = fcp_stream_feed(&s_, p, left, &used, &f);
            p += used;
            left -= used;
            if (e == FCP_ERR_OK) {
                out.emplace_back(e, f.id, f.seq, to_bytes(f.payload, f.len));
            } else if (e != FCP_ERR_AGAIN) {
                out.emplace_back(e, -1, -1, nb::bytes("", 0));
            }
        } while (e != FCP_ERR_AGAIN);
        return out;
    }

    int flush()
    {
        return fcp_stream_flush(&s_);
    }
    uint32_t frames_ok() const
    {
        return s_.frames_ok;
    }
    uint32_t frames_bad() const
    {
        return s_.frames_bad;
    }
    uint32_t bytes_skipped() const
    {
        return s_.bytes_skipped;
    }

  private:
    fcp_stream_t s_;
};

// Metadata of every message: (id, name, dir, accept mask, reply id, timeout_ms, payload_len,
// [(name, ctype, count, unit, min, max, doc)]).
nb::list messages()
{
    nb::list out;
    for (size_t i = 0; i < fcp_msg_info_count(); ++i) {
        const fcp_msg_info_t *mi = fcp_msg_info_at(i);
        nb::list fields;
        for (unsigned k = 0; k < mi->field_count; ++k) {
            const fcp_field_info_t &f = mi->fields[k];
            fields.append(nb::make_tuple(f.name, f.ctype, f.count, f.unit, f.min, f.max, f.doc));
        }
        out.append(
            nb::make_tuple(mi->id, mi->name, mi->dir, mi->accept, mi->reply, mi->timeout_ms, mi->payload_len, fields));
    }
    return out;
}

std::tuple<int, std::string> version_check(int major, int minor)
{
    char msg[256];
    fcp_err_t e = fcp_version_check(static_cast<uint8_t>(major), static_cast<uint8_t>(minor), msg, sizeof msg);
    return {e, msg};
}

nb::dict usb_descriptors()
{
    nb::dict d;
    d["device"] = to_bytes(fcp_usb_device_desc, sizeof fcp_usb_device_desc);
    d["configuration"] = to_bytes(fcp_usb_config_desc, sizeof fcp_usb_config_desc);
    d["bos"] = to_bytes(fcp_usb_bos_desc, sizeof fcp_usb_bos_desc);
    d["msos20"] = to_bytes(fcp_usb_msos20_set, sizeof fcp_usb_msos20_set);
    for (uint8_t i = 0; i < FCP_USB_STRI_COUNT; ++i) {
        uint16_t len = 0;
        const uint8_t *s = fcp_usb_string_desc(i, &len);
        if (s) {
            d[("string" + std::to_string(i)).c_str()] = to_bytes(s, len);
        }
    }
    return d;
}

nb::bytes usb_serial(uint32_t a, uint32_t b, uint32_t c)
{
    const uint32_t uid[3] = {a, b, c};
    uint8_t out[FCP_USB_SERIAL_DESC_LEN];
    size_t n = fcp_usb_serial_desc(uid, out, sizeof out);
    return to_bytes(out, n);
}

} // namespace

void bind_protocol(nb::module_ &m)
{
    m.def(
        "protocol_frame",
        [](int msg_id, int seq, const nb::bytes &payload) {
            uint8_t out[FCP_MAX_FRAME];
            size_t n = 0;
            fcp_err_t e = fcp_frame_encode(static_cast<uint8_t>(msg_id), static_cast<uint16_t>(seq), bytes_ptr(payload),
                                           payload.size(), out, sizeof out, &n);
            return nb::make_tuple(static_cast<int>(e), to_bytes(out, e == FCP_ERR_OK ? n : 0));
        },
        "msg_id"_a, "seq"_a, "payload"_a, "(error code, frame) around raw payload bytes (fcp_frame_encode).");
    m.def(
        "protocol_crc32", [](const nb::bytes &b) { return fcp_crc32(bytes_ptr(b), b.size()); }, "data"_a,
        "CRC-32/ISO-HDLC of data (the frame trailer CRC).");
    m.def("protocol_encode", &encode, "msg_id"_a, "seq"_a, "values"_a,
          "Encode a frame from flattened field values: (err, field, detail, frame).");
    m.def("protocol_decode", &decode, "frame"_a,
          "Decode one frame at the start of the data: (err, field, detail, consumed, id, seq, values).");
    m.def("protocol_messages", &messages, "Message metadata from the C table.");
    m.def(
        "protocol_error_text",
        [](int e) {
            auto c = static_cast<fcp_err_t>(e);
            return std::make_tuple(std::string(fcp_err_name(c)), std::string(fcp_err_meaning(c)),
                                   std::string(fcp_err_remedy(c)));
        },
        "code"_a, "(name, meaning, remedy) of an error code.");
    m.def(
        "protocol_fault_text",
        [](int f) {
            auto c = static_cast<fcp_fault_t>(f);
            return std::make_tuple(std::string(fcp_fault_name(c)), std::string(fcp_fault_meaning(c)),
                                   std::string(fcp_fault_remedy(c)));
        },
        "code"_a, "(name, meaning, remedy) of a fault code.");
    m.def(
        "protocol_state_accepts",
        [](int state, int msg_id) {
            return fcp_state_accepts(static_cast<fcp_state_t>(state), static_cast<uint8_t>(msg_id));
        },
        "state"_a, "msg_id"_a, "Whether a device in `state` executes request `msg_id`.");
    m.def("protocol_version_check", &version_check, "major"_a, "minor"_a,
          "(err, message): compare a device's protocol version with this codec's.");
    m.def("protocol_usb_descriptors", &usb_descriptors, "The USB descriptor tables the device serves.");
    m.def("protocol_usb_serial", &usb_serial, "uid0"_a, "uid1"_a, "uid2"_a,
          "Serial-number string descriptor built from a 96-bit unique id.");
    m.attr("PROTOCOL_MAJOR") = FCP_PROTO_MAJOR;
    m.attr("PROTOCOL_MINOR") = FCP_PROTO_MINOR;

    nb::class_<Stream>(m, "ProtocolStream", "Streaming frame decoder with resynchronisation (fcp_stream).")
        .def(nb::init<>())
        .def("feed", &Stream::feed, "data"_a, "Feed bytes; verdicts in order: (err, id, seq, payload).")
        .def("flush", &Stream::flush, "End of input: TRUNCATED, GARBAGE or AGAIN; resets the decoder.")
        .def_prop_ro("frames_ok", &Stream::frames_ok)
        .def_prop_ro("frames_bad", &Stream::frames_bad)
        .def_prop_ro("bytes_skipped", &Stream::bytes_skipped);
}

// SPDX-License-Identifier: MIT
// filtercam._core bindings of the scan journal (filtercam/journal.h); filtercam.scan.journal wraps them.
// Errors raise RuntimeError("CODE\tmessage") like exr.cpp; the codes are in exr_result_codes.
#include <nanobind/nanobind.h>
#include <nanobind/stl/string.h>

#include <string>

#include "bindings.hpp"

extern "C" {
#include "filtercam/journal.h"
}

namespace
{

[[noreturn]] void fail(fc_result rc, const char *msg)
{
    throw std::runtime_error(std::to_string(static_cast<int>(rc)) + "\t" + msg);
}

struct Journal {
    fc_journal *j = nullptr;
    uint64_t torn = 0;
    explicit Journal(const std::string &path)
    {
        char err[1024] = "";
        fc_result rc = fc_journal_open(path.c_str(), &j, &torn, err, sizeof err);
        if (rc != FC_OK) {
            fail(rc, err);
        }
    }
    ~Journal()
    {
        fc_journal_close(j);
    }
    fc_journal *live()
    {
        if (!j) {
            fail(FC_ERR_STATE, "the journal is closed");
        }
        return j;
    }
};

} // namespace

void bind_journal(nb::module_ &m)
{
    nb::class_<Journal>(m, "Journal", "An append-only, fsynced, CRC-checked scan journal (fc_journal)")
        .def(nb::init<const std::string &>(), nb::arg("path"))
        .def_ro("torn_bytes", &Journal::torn, "Bytes of a damaged last record cut off when it was opened")
        .def("__len__", [](Journal &s) { return fc_journal_count(s.live()); })
        .def(
            "record",
            [](Journal &s, size_t i) {
                size_t len = 0;
                const uint8_t *p = fc_journal_record(s.live(), i, &len);
                if (!p) {
                    throw nb::index_error();
                }
                return nb::bytes(reinterpret_cast<const char *>(p), len);
            },
            nb::arg("index"))
        .def(
            "append",
            [](Journal &s, nb::bytes payload) {
                char err[1024] = "";
                fc_result rc;
                std::string copy(payload.c_str(), payload.size());
                fc_journal *j = s.live(); // may raise: not while the GIL is released
                {
                    nb::gil_scoped_release unlocked;
                    rc = fc_journal_append(j, copy.data(), copy.size(), err, sizeof err);
                }
                if (rc != FC_OK) {
                    fail(rc, err);
                }
            },
            nb::arg("payload"), "Append one record and make it durable before returning")
        .def("close", [](Journal &s) {
            fc_journal_close(s.j);
            s.j = nullptr;
        });
    m.attr("journal_busy_code") = static_cast<int>(FC_ERR_BUSY);
}

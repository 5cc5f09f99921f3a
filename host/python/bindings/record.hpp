// SPDX-License-Identifier: MIT
// Python dicts of named values, for the C structs the bindings hand to Python as plain records (statistics, clock
// estimate, frame information, formats): one expression per record instead of a block of d["name"] = s.name lines.
#pragma once
#include <nanobind/nanobind.h>

#include <initializer_list>
#include <utility>

namespace fc_bind
{
namespace nb = nanobind;

// One entry of a record: a name and its value converted to Python.
struct field {
    const char *name;
    nb::object value;
    template <typename T> field(const char *n, T &&v) : name(n), value(nb::cast(std::forward<T>(v)))
    {
    }
};

// The dict of the fields, in their order.
inline nb::dict record(std::initializer_list<field> fields)
{
    nb::dict d;
    for (const field &f : fields) {
        d[f.name] = f.value;
    }
    return d;
}

// The value if the C struct says it is known, else None.
template <typename T> nb::object known(bool present, T v)
{
    return present ? nb::cast(v) : nb::none();
}

} // namespace fc_bind

// SPDX-License-Identifier: MIT
// filtercam._core bindings of the OpenEXR module (filtercam/exr.h): write and read whole images with their typed
// attributes; filtercam.exr gives them Python types and exceptions. Errors raise RuntimeError("CODE\tmessage")
// with CODE the fc_result value, which filtercam.exr maps through exr_result_codes (no numbers in Python).
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include <algorithm>
#include <cstdint>
#include <optional>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "bindings.hpp"

extern "C" {
#include "filtercam/exr.h"
}

namespace
{

using Plane = nb::ndarray<nb::ndim<2>, nb::c_contig, nb::device::cpu>;
using OutF = nb::ndarray<nb::numpy, float, nb::ndim<2>>;
using OutU = nb::ndarray<nb::numpy, uint32_t, nb::ndim<2>>;
using Channel = std::tuple<std::string, std::string, Plane>;
using Attr = std::tuple<std::string, std::string, nb::object>;

const char *const kTypes[] = {"uint", "half", "float"};
const char *const kAttrTypes[] = {"string", "int", "double", "v2i", "floatvector", "int64vector", "doublevector"};
const char *const kCompressions[] = {"zip", "none", "rle", "zips", "piz"};

[[noreturn]] void fail(fc_result rc, const std::string &msg)
{
    throw std::runtime_error(std::to_string(static_cast<int>(rc)) + "\t" + msg);
}

template <size_t N> int index_of(const char *const (&names)[N], const std::string &s, const char *what)
{
    for (size_t i = 0; i < N; ++i) {
        if (s == names[i]) {
            return static_cast<int>(i);
        }
    }
    fail(FC_ERR_INVALID_ARGUMENT, std::string("unknown ") + what + " \"" + s + "\"");
}

// An attribute's value with its backing storage (vectors) kept alive for the write.
struct AttrStore {
    fc_exr_attr attr{};
    std::string name, text;
    std::vector<float> floats;
    std::vector<int64_t> int64s;
    std::vector<double> doubles;
};

void fill_attr(AttrStore &st, const Attr &a)
{
    const auto &[name, type, value] = a;
    st.name = name;
    st.attr.name = st.name.c_str();
    st.attr.type = static_cast<fc_exr_attr_type>(index_of(kAttrTypes, type, "attribute type"));
    st.attr.count = 1;
    switch (st.attr.type) {
    case FC_EXR_ATTR_STRING:
        st.text = nb::cast<std::string>(value);
        st.attr.value.s = st.text.c_str();
        break;
    case FC_EXR_ATTR_INT:
        st.attr.value.i = nb::cast<int32_t>(value);
        break;
    case FC_EXR_ATTR_DOUBLE:
        st.attr.value.d = nb::cast<double>(value);
        break;
    case FC_EXR_ATTR_V2I: {
        auto v = nb::cast<std::vector<int32_t>>(value);
        if (v.size() != 2) {
            fail(FC_ERR_INVALID_ARGUMENT, "attribute \"" + name + "\": a v2i needs two integers");
        }
        st.attr.count = 2, st.attr.value.v2i[0] = v[0], st.attr.value.v2i[1] = v[1];
        break;
    }
    case FC_EXR_ATTR_FLOATS:
        st.floats = nb::cast<std::vector<float>>(value);
        st.attr.count = static_cast<int32_t>(st.floats.size()), st.attr.value.floats = st.floats.data();
        break;
    case FC_EXR_ATTR_INT64S:
        st.int64s = nb::cast<std::vector<int64_t>>(value);
        st.attr.count = static_cast<int32_t>(st.int64s.size()), st.attr.value.int64s = st.int64s.data();
        break;
    case FC_EXR_ATTR_DOUBLES:
        st.doubles = nb::cast<std::vector<double>>(value);
        st.attr.count = static_cast<int32_t>(st.doubles.size()), st.attr.value.doubles = st.doubles.data();
        break;
    }
}

void exr_write(const std::string &path, const std::vector<Channel> &channels, const std::vector<Attr> &attrs,
               const std::string &compression)
{
    if (channels.empty()) {
        fail(FC_ERR_INVALID_ARGUMENT, path + ": an image needs at least one channel");
    }
    std::vector<fc_exr_channel> ch(channels.size());
    std::vector<std::string> names(channels.size());
    size_t rows = std::get<2>(channels[0]).shape(0), cols = std::get<2>(channels[0]).shape(1);
    for (size_t i = 0; i < channels.size(); ++i) {
        const auto &[name, type, plane] = channels[i];
        names[i] = name;
        ch[i].name = names[i].c_str();
        ch[i].type = static_cast<fc_exr_type>(index_of(kTypes, type, "channel type"));
        bool want_uint = ch[i].type == FC_EXR_UINT;
        bool ok = plane.dtype() == (want_uint ? nb::dtype<uint32_t>() : nb::dtype<float>());
        if (!ok) {
            fail(FC_ERR_INVALID_ARGUMENT,
                 path + ": channel \"" + name + "\" needs a " + (want_uint ? "uint32" : "float32") + " array");
        }
        if (plane.shape(0) != rows || plane.shape(1) != cols) {
            fail(FC_ERR_INVALID_ARGUMENT, path + ": channel \"" + name + "\" has another shape than the first");
        }
        ch[i].data = const_cast<void *>(plane.data());
    }
    std::vector<AttrStore> store(attrs.size());
    std::vector<fc_exr_attr> at(attrs.size());
    for (size_t i = 0; i < attrs.size(); ++i) {
        fill_attr(store[i], attrs[i]), at[i] = store[i].attr;
    }
    fc_exr_image img{};
    img.width = static_cast<int32_t>(cols), img.height = static_cast<int32_t>(rows);
    img.compression = static_cast<fc_exr_compression>(index_of(kCompressions, compression, "compression"));
    img.channels = ch.data(), img.channel_count = ch.size(), img.attrs = at.data(), img.attr_count = at.size();
    char err[1024] = "";
    fc_result rc;
    {
        nb::gil_scoped_release unlocked;
        rc = fc_exr_write(path.c_str(), &img, err, sizeof err);
    }
    if (rc != FC_OK) {
        fail(rc, err);
    }
}

nb::object attr_value(const fc_exr_attr &a)
{
    switch (a.type) {
    case FC_EXR_ATTR_STRING:
        return nb::str(a.value.s);
    case FC_EXR_ATTR_INT:
        return nb::int_(a.value.i);
    case FC_EXR_ATTR_DOUBLE:
        return nb::float_(a.value.d);
    case FC_EXR_ATTR_V2I:
        return nb::make_tuple(a.value.v2i[0], a.value.v2i[1]);
    case FC_EXR_ATTR_FLOATS:
        return nb::cast(std::vector<float>(a.value.floats, a.value.floats + a.count));
    case FC_EXR_ATTR_INT64S:
        return nb::cast(std::vector<int64_t>(a.value.int64s, a.value.int64s + a.count));
    case FC_EXR_ATTR_DOUBLES:
        return nb::cast(std::vector<double>(a.value.doubles, a.value.doubles + a.count));
    }
    return nb::none();
}

struct Reader {
    fc_exr_reader *r = nullptr;
    ~Reader()
    {
        fc_exr_close(r);
    }
};

// (width, height, compression, [(name, type)], [(name, type, value)], (tile width, tile height) or (0, 0)) of the
// file's header.
nb::tuple exr_header(const std::string &path)
{
    Reader rd;
    char err[1024] = "";
    fc_result rc = fc_exr_open(path.c_str(), &rd.r, err, sizeof err);
    if (rc != FC_OK) {
        fail(rc, err);
    }
    nb::list chans, attrs;
    for (size_t i = 0; i < fc_exr_channel_count(rd.r); ++i) {
        const char *name;
        fc_exr_type type;
        fc_exr_channel_at(rd.r, i, &name, &type);
        chans.append(nb::make_tuple(nb::str(name), nb::str(kTypes[type])));
    }
    for (size_t i = 0; i < fc_exr_attr_count(rd.r); ++i) {
        fc_exr_attr a;
        fc_exr_attr_at(rd.r, i, &a);
        attrs.append(nb::make_tuple(nb::str(a.name), nb::str(kAttrTypes[a.type]), attr_value(a)));
    }
    int32_t tw = 0, th = 0;
    fc_exr_tile_size(rd.r, &tw, &th);
    return nb::make_tuple(fc_exr_width(rd.r), fc_exr_height(rd.r), nb::str(kCompressions[fc_exr_compression_of(rd.r)]),
                          chans, attrs, nb::make_tuple(tw, th));
}

// The named channels ((name, type) pairs that must match the file) as float32 / uint32 arrays [height, width]: the
// whole image, or the region (x, y, width, height).
nb::list exr_read(const std::string &path, const std::vector<std::tuple<std::string, std::string>> &wanted,
                  const std::optional<std::tuple<int32_t, int32_t, int32_t, int32_t>> &region)
{
    Reader rd;
    char err[1024] = "";
    fc_result rc = fc_exr_open(path.c_str(), &rd.r, err, sizeof err);
    if (rc != FC_OK) {
        fail(rc, err);
    }
    auto [x, y, rw, rh] = region.value_or(std::make_tuple(0, 0, fc_exr_width(rd.r), fc_exr_height(rd.r)));
    if (rw <= 0 || rh <= 0) {
        fail(FC_ERR_INVALID_ARGUMENT, path + ": a region needs a positive width and height");
    }
    size_t w = static_cast<size_t>(rw), h = static_cast<size_t>(rh);
    std::vector<fc_exr_channel> ch(wanted.size());
    nb::list out;
    for (size_t i = 0; i < wanted.size(); ++i) {
        ch[i].name = std::get<0>(wanted[i]).c_str();
        ch[i].type = static_cast<fc_exr_type>(index_of(kTypes, std::get<1>(wanted[i]), "channel type"));
        size_t shape[2] = {h, w};
        if (ch[i].type == FC_EXR_UINT) {
            auto *buf = new uint32_t[w * h];
            nb::capsule owner(buf, [](void *p) noexcept { delete[] static_cast<uint32_t *>(p); });
            out.append(OutU(buf, 2, shape, owner));
            ch[i].data = buf;
        } else {
            auto *buf = new float[w * h];
            nb::capsule owner(buf, [](void *p) noexcept { delete[] static_cast<float *>(p); });
            out.append(OutF(buf, 2, shape, owner));
            ch[i].data = buf;
        }
    }
    {
        nb::gil_scoped_release unlocked;
        rc = fc_exr_read_region(rd.r, x, y, rw, rh, ch.data(), ch.size(), err, sizeof err);
    }
    if (rc != FC_OK) {
        fail(rc, err);
    }
    return out;
}

// The description of an image written piece by piece (uncompressed; channel buffers unused), owning its strings.
struct Description {
    std::vector<std::string> names;
    std::vector<fc_exr_type> types;
    std::vector<fc_exr_channel> ch;
    std::vector<AttrStore> store;
    std::vector<fc_exr_attr> at;
    fc_exr_image img{};

    Description(int32_t width, int32_t height, const std::vector<std::tuple<std::string, std::string>> &channels,
                const std::vector<Attr> &attrs)
        : ch(channels.size()), store(attrs.size()), at(attrs.size())
    {
        names.reserve(channels.size());
        for (size_t i = 0; i < channels.size(); ++i) {
            names.push_back(std::get<0>(channels[i]));
            ch[i].name = names[i].c_str();
            ch[i].type = static_cast<fc_exr_type>(index_of(kTypes, std::get<1>(channels[i]), "channel type"));
            types.push_back(ch[i].type);
        }
        for (size_t i = 0; i < attrs.size(); ++i) {
            fill_attr(store[i], attrs[i]), at[i] = store[i].attr;
        }
        img.width = width, img.height = height, img.compression = FC_EXR_NONE;
        img.channels = ch.data(), img.channel_count = ch.size(), img.attrs = at.data(), img.attr_count = at.size();
    }

    // The planes' data after checking that each is `rows` × `cols` of its channel's type (rows 0: any).
    std::vector<const void *> data_of(const std::string &path, const std::vector<Plane> &planes, size_t rows,
                                      size_t cols) const
    {
        if (planes.size() != names.size()) {
            fail(FC_ERR_INVALID_ARGUMENT, path + ": " + std::to_string(names.size()) + " channels expected");
        }
        std::vector<const void *> data(planes.size());
        for (size_t i = 0; i < planes.size(); ++i) {
            bool want_uint = types[i] == FC_EXR_UINT;
            if (planes[i].dtype() != (want_uint ? nb::dtype<uint32_t>() : nb::dtype<float>()) ||
                (rows && planes[i].shape(0) != rows) || planes[i].shape(0) != planes[0].shape(0) ||
                planes[i].shape(1) != cols) {
                fail(FC_ERR_INVALID_ARGUMENT,
                     path + ": channel \"" + names[i] + "\" needs " + std::to_string(rows ? rows : planes[0].shape(0)) +
                         " rows of " + std::to_string(cols) + " " + (want_uint ? "uint32" : "float32") + " values");
            }
            data[i] = planes[i].data();
        }
        return data;
    }
};

// An image written piece by piece: rows top to bottom (fc_exr_rows_*) or tiles in any order (fc_exr_tiles_*);
// uncompressed, atomic on commit; a writer dropped uncommitted removes its temporary file.
class PieceWriter
{
  public:
    PieceWriter(const std::string &path, int32_t width, int32_t height,
                const std::vector<std::tuple<std::string, std::string>> &channels, const std::vector<Attr> &attrs,
                int32_t tile_width, int32_t tile_height)
        : path_(path), desc_(width, height, channels, attrs), tile_w_(tile_width), tile_h_(tile_height)
    {
        char err[1024] = "";
        fc_result rc = tile_w_
                           ? fc_exr_tiles_begin(path.c_str(), &desc_.img, tile_w_, tile_h_, &tiles_, err, sizeof err)
                           : fc_exr_rows_begin(path.c_str(), &desc_.img, &rows_, err, sizeof err);
        if (rc != FC_OK) {
            fail(rc, err);
        }
    }
    ~PieceWriter()
    {
        discard();
    }
    PieceWriter(const PieceWriter &) = delete;
    PieceWriter &operator=(const PieceWriter &) = delete;

    void write(const std::vector<Plane> &planes)
    {
        if (!rows_) {
            fail(FC_ERR_STATE, path_ + ": not a row writer, or the file was already committed or discarded");
        }
        auto data = desc_.data_of(path_, planes, 0, static_cast<size_t>(desc_.img.width));
        size_t count = planes.empty() ? 0 : planes[0].shape(0);
        call([&](char *err, size_t n) {
            return fc_exr_rows_write(rows_, data.data(), static_cast<int32_t>(count), err, n);
        });
    }

    void write_tile(int32_t tx, int32_t ty, const std::vector<Plane> &planes)
    {
        if (!tiles_) {
            fail(FC_ERR_STATE, path_ + ": not a tile writer, or the file was already committed or discarded");
        }
        // the tile's size: its columns and rows inside the image (none for a tile outside, which the C call refuses
        // before it reads any plane)
        int64_t w = std::min<int64_t>(tile_w_, desc_.img.width - int64_t{tx} * tile_w_),
                h = std::min<int64_t>(tile_h_, desc_.img.height - int64_t{ty} * tile_h_);
        bool inside = tx >= 0 && ty >= 0 && w > 0 && h > 0;
        auto data = inside ? desc_.data_of(path_, planes, static_cast<size_t>(h), static_cast<size_t>(w))
                           : std::vector<const void *>(desc_.names.size(), nullptr);
        call([&](char *err, size_t n) { return fc_exr_tiles_write(tiles_, tx, ty, data.data(), err, n); });
    }

    void commit()
    {
        if (!rows_ && !tiles_) {
            fail(FC_ERR_STATE, path_ + ": the file was already committed or discarded");
        }
        fc_exr_row_writer *rows = std::exchange(rows_, nullptr);
        fc_exr_tile_writer *tiles = std::exchange(tiles_, nullptr);
        call([&](char *err, size_t n) {
            return tiles ? fc_exr_tiles_commit(tiles, err, n) : fc_exr_rows_commit(rows, err, n);
        });
    }

    void discard()
    {
        fc_exr_rows_discard(std::exchange(rows_, nullptr));
        fc_exr_tiles_discard(std::exchange(tiles_, nullptr));
    }

  private:
    // Run a C call without the GIL and raise its error.
    template <typename F> void call(F &&f)
    {
        char err[1024] = "";
        fc_result rc;
        {
            nb::gil_scoped_release unlocked;
            rc = f(err, sizeof err);
        }
        if (rc != FC_OK) {
            fail(rc, err);
        }
    }

    std::string path_;
    Description desc_;
    int32_t tile_w_, tile_h_;
    fc_exr_row_writer *rows_ = nullptr;
    fc_exr_tile_writer *tiles_ = nullptr;
};

} // namespace

void bind_exr(nb::module_ &m)
{
    nb::class_<PieceWriter>(m, "ExrPieceWriter",
                            "An uncompressed OpenEXR image written row by row (tile size 0) or tile by tile, atomic "
                            "on commit.")
        .def(nb::init<const std::string &, int32_t, int32_t, const std::vector<std::tuple<std::string, std::string>> &,
                      const std::vector<Attr> &, int32_t, int32_t>(),
             nb::arg("path"), nb::arg("width"), nb::arg("height"), nb::arg("channels"), nb::arg("attrs"),
             nb::arg("tile_width") = 0, nb::arg("tile_height") = 0)
        .def("write", &PieceWriter::write, nb::arg("planes"), "The next rows: one 2-D array per channel.")
        .def("write_tile", &PieceWriter::write_tile, nb::arg("tx"), nb::arg("ty"), nb::arg("planes"),
             "Tile (tx, ty): one 2-D array per channel.")
        .def("commit", &PieceWriter::commit, "Finish, check and rename into place.")
        .def("discard", &PieceWriter::discard, "Abandon the file.");
    m.def("exr_write", &exr_write, nb::arg("path"), nb::arg("channels"), nb::arg("attrs"), nb::arg("compression"),
          "Write an OpenEXR image atomically: channels [(name, 'uint'|'half'|'float', 2-D array)], attributes "
          "[(name, type, value)].");
    m.def("exr_header", &exr_header, nb::arg("path"),
          "(width, height, compression, [(channel, type)], [(attribute, type, value)]) of an OpenEXR image.");
    m.def("exr_read", &exr_read, nb::arg("path"), nb::arg("channels"), nb::arg("region") = nb::none(),
          "The named channels [(name, type)] of an OpenEXR image (or of its region (x, y, width, height)) as 2-D "
          "arrays.");
    nb::dict codes;
    codes["FC_ERR_NULL_ARGUMENT"] = static_cast<int>(FC_ERR_NULL_ARGUMENT);
    codes["FC_ERR_INVALID_ARGUMENT"] = static_cast<int>(FC_ERR_INVALID_ARGUMENT);
    codes["FC_ERR_NO_MEMORY"] = static_cast<int>(FC_ERR_NO_MEMORY);
    codes["FC_ERR_IO"] = static_cast<int>(FC_ERR_IO);
    codes["FC_ERR_FORMAT"] = static_cast<int>(FC_ERR_FORMAT);
    codes["FC_ERR_ACCESS"] = static_cast<int>(FC_ERR_ACCESS);
    codes["FC_ERR_NO_SPACE"] = static_cast<int>(FC_ERR_NO_SPACE);
    m.attr("exr_result_codes") = codes;
}

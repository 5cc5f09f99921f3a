// SPDX-License-Identifier: MIT
// filtercam._core bindings of the camera calibration and the HDR merge (filtercam/calib.h, filtercam/hdr.h).
// A Calibration owns an fc_calibration; its maps are numpy views of the C buffers (zero copy, writable). Frames
// cross as 2D uint16 arrays (any row stride, unit column stride); the merge writes into caller-owned float32
// arrays or new ones, with the GIL released.
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include <cstring>
#include <optional>
#include <string>
#include <tuple>
#include <vector>

#include "bindings.hpp"
#include "calib_common.hpp"

extern "C" {
#include "filtercam/calib.h"
#include "filtercam/hdr.h"
}

namespace
{

using Frame = nb::ndarray<const uint16_t, nb::ndim<2>, nb::device::cpu>;
using OutF = nb::ndarray<float, nb::ndim<2>, nb::device::cpu>;
using Table = nb::ndarray<const float, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using Curve = nb::ndarray<const double, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using Codes = nb::ndarray<const uint16_t, nb::ndim<2>, nb::c_contig, nb::device::cpu>;

using fc_calib_bind::Calibration;
using fc_calib_bind::check;
using fc_calib_bind::fail;

// A map of the calibration as a numpy view owned by the Python Calibration object (zero copy, writable).
template <typename T, T *fc_calibration::*Map> nb::ndarray<nb::numpy, T, nb::ndim<2>> map_prop(nb::handle h)
{
    Calibration &self = nb::cast<Calibration &>(h);
    const size_t shape[2] = {self.c.height, self.c.width};
    return nb::ndarray<nb::numpy, T, nb::ndim<2>>(self.c.*Map, 2, shape, h);
}

// Frames of the calibration's size as C views (the arrays stay referenced by the caller's list).
template <typename F>
std::vector<F> frames_of(const fc_calibration &c, const std::vector<Frame> &frames,
                         const std::vector<double> &exposures)
{
    if (frames.size() != exposures.size()) {
        fail(FC_ERR_INVALID_ARGUMENT, "one exposure per frame is needed");
    }
    std::vector<F> out;
    for (size_t i = 0; i < frames.size(); ++i) {
        const Frame &f = frames[i];
        if (f.shape(0) != c.height || f.shape(1) != c.width || f.stride(1) != 1) {
            fail(FC_ERR_INVALID_ARGUMENT, "frame " + std::to_string(i) + " is " + std::to_string(f.shape(1)) + "x" +
                                              std::to_string(f.shape(0)) + ", the calibration " +
                                              std::to_string(c.width) + "x" + std::to_string(c.height) +
                                              " (rows must be contiguous)");
        }
        out.push_back(F{f.data(), static_cast<size_t>(f.stride(0)), exposures[i]});
    }
    return out;
}

// An output image: the caller's float32 array (height x width, rows contiguous) or a new one.
struct Out {
    nb::object array;
    float *data;
    size_t stride;
};

Out output_or_new(const std::optional<nb::object> &given, const fc_calibration &c, const char *what)
{
    if (given && !given->is_none()) {
        OutF a;
        if (!nb::try_cast(*given, a) || a.shape(0) != c.height || a.shape(1) != c.width || a.stride(1) != 1) {
            fail(FC_ERR_INVALID_ARGUMENT,
                 std::string(what) + ": the output must be a float32 array of height x width with contiguous rows");
        }
        return Out{*given, a.data(), static_cast<size_t>(a.stride(0))};
    }
    float *p = new float[static_cast<size_t>(c.width) * c.height];
    nb::capsule owner(p, [](void *q) noexcept { delete[] static_cast<float *>(q); });
    const size_t shape[2] = {c.height, c.width};
    return Out{nb::cast(nb::ndarray<nb::numpy, float, nb::ndim<2>>(p, 2, shape, owner)), p, c.width};
}

nb::dict stats_dict(const fc_hdr_stats &s)
{
    nb::dict d;
    d["pixels"] = s.pixels;
    d["defective"] = s.defective;
    d["saturated"] = s.saturated;
    d["underexposed"] = s.underexposed;
    return d;
}

} // namespace

void bind_hdr(nb::module_ &m)
{
    nb::class_<Calibration>(m, "Calibration",
                            "A camera calibration (filtercam/calib.h): noise model and per-pixel maps")
        .def(nb::init<uint32_t, uint32_t, double>(), nb::arg("width"), nb::arg("height"), nb::arg("black_level") = 0.0)
        .def_static(
            "load",
            [](const std::string &path) {
                auto *cal = new Calibration();
                char err[512] = "";
                const fc_result rc = fc_calibration_load(&cal->c, path.c_str(), err, sizeof err);
                if (rc != FC_OK) {
                    delete cal;
                    fail(rc, err);
                }
                return cal;
            },
            nb::arg("path"), nb::rv_policy::take_ownership, "Load a calibration written by save()")
        .def(
            "save",
            [](Calibration &self, const std::string &path, std::optional<std::string> extra_json) {
                char err[512] = "";
                check(fc_calibration_save(&self.c, path.c_str(), extra_json ? extra_json->c_str() : nullptr, err,
                                          sizeof err),
                      err);
            },
            nb::arg("path"), nb::arg("extra_json") = nb::none(),
            "Write PATH.exr and its PATH.json sidecar atomically (extra_json: a JSON object's members to add)")
        .def("set_id", [](Calibration &self) { fc_calibration_set_id(&self.c); })
        .def_prop_ro("width", [](const Calibration &self) { return self.c.width; })
        .def_prop_ro("height", [](const Calibration &self) { return self.c.height; })
        .def_prop_rw(
            "gain", [](const Calibration &self) { return self.c.gain; },
            [](Calibration &self, double v) { self.c.gain = v; })
        .def_prop_rw(
            "read_noise", [](const Calibration &self) { return self.c.read_noise; },
            [](Calibration &self, double v) { self.c.read_noise = v; })
        .def_prop_rw(
            "saturation", [](const Calibration &self) { return self.c.saturation; },
            [](Calibration &self, double v) { self.c.saturation = v; })
        .def_prop_rw(
            "id", [](const Calibration &self) { return std::string(self.c.id); },
            [](Calibration &self, const std::string &v) {
                std::snprintf(self.c.id, sizeof self.c.id, "%s", v.c_str());
            })
        .def_prop_ro("black", &map_prop<float, &fc_calibration::black>)
        .def_prop_ro("dark_rate", &map_prop<float, &fc_calibration::dark_rate>)
        .def_prop_ro("flat", &map_prop<float, &fc_calibration::flat>)
        .def_prop_ro("defect", &map_prop<uint8_t, &fc_calibration::defect>)
        .def(
            "fit_dark",
            [](Calibration &self, const std::vector<Frame> &frames, const std::vector<double> &exposures,
               double hot_sigmas) {
                auto f = frames_of<fc_calib_frame>(self.c, frames, exposures);
                char err[512] = "";
                fc_result rc;
                {
                    nb::gil_scoped_release release;
                    rc = fc_calibration_fit_dark(&self.c, f.data(), static_cast<uint32_t>(f.size()), hot_sigmas, err,
                                                 sizeof err);
                }
                check(rc, err);
            },
            nb::arg("frames"), nb::arg("exposures"), nb::arg("hot_sigmas") = 8.0)
        .def(
            "fit_flat",
            [](Calibration &self, const std::vector<Frame> &frames, const std::vector<double> &exposures,
               double dead_tolerance) {
                auto f = frames_of<fc_calib_frame>(self.c, frames, exposures);
                char err[512] = "";
                fc_linearity lin{};
                fc_result rc;
                {
                    nb::gil_scoped_release release;
                    rc = fc_calibration_fit_flat(&self.c, f.data(), static_cast<uint32_t>(f.size()), dead_tolerance,
                                                 &lin, err, sizeof err);
                }
                check(rc, err);
                return fc_calib_bind::linearity_dict(lin);
            },
            nb::arg("frames"), nb::arg("exposures"), nb::arg("dead_tolerance") = 0.5)
        .def(
            "fit_saturation",
            [](Calibration &self, const Frame &frame, double exposure, double margin_dn) {
                auto f = frames_of<fc_calib_frame>(self.c, {frame}, {exposure});
                char err[512] = "";
                check(fc_calibration_fit_saturation(&self.c, f.data(), margin_dn, err, sizeof err), err);
            },
            nb::arg("frame"), nb::arg("exposure"), nb::arg("margin_dn") = 4.0)
        .def(
            "apply",
            [](Calibration &self, const Frame &frame, double exposure) {
                auto f = frames_of<fc_calib_frame>(self.c, {frame}, {exposure});
                Out out = output_or_new(std::nullopt, self.c, "apply");
                fc_result rc;
                {
                    nb::gil_scoped_release release;
                    rc = fc_calibration_apply(&self.c, f[0].data, f[0].stride, exposure, out.data, out.stride);
                }
                check(rc, "");
                return out.array;
            },
            nb::arg("frame"), nb::arg("exposure"),
            "Irradiance estimate (e-/s) of one raw frame; NaN at defects and saturated samples");

    m.def(
        "hdr_merge",
        [](Calibration &cal, const std::vector<Frame> &frames, const std::vector<double> &exposures, int32_t threads,
           int32_t refinements, double saturation_sigmas, double well_exposed_low, double background,
           std::optional<Table> response, std::optional<nb::object> out_irradiance,
           std::optional<nb::object> out_variance, const std::string &kernel) {
            auto f = frames_of<fc_hdr_frame>(cal.c, frames, exposures);
            fc_hdr_options opt;
            fc_hdr_options_default(&opt);
            opt.threads = threads;
            opt.refinements = refinements;
            opt.saturation_sigmas = saturation_sigmas;
            opt.well_exposed_low = well_exposed_low;
            opt.background = background;
            if (kernel == "portable") {
                opt.kernel = FC_HDR_KERNEL_PORTABLE;
            } else if (kernel == "avx2") {
                opt.kernel = FC_HDR_KERNEL_AVX2;
            } else if (kernel == "avx512") {
                opt.kernel = FC_HDR_KERNEL_AVX512;
            } else if (kernel != "auto") {
                fail(FC_ERR_INVALID_ARGUMENT, "kernel '" + kernel + "': use auto, portable, avx2 or avx512");
            }
            if (response) {
                opt.response = response->data();
                opt.response_size = static_cast<uint32_t>(response->shape(0));
            }
            Out irr = output_or_new(out_irradiance, cal.c, "irradiance");
            Out var = output_or_new(out_variance, cal.c, "variance");
            if (irr.stride != var.stride) {
                fail(FC_ERR_INVALID_ARGUMENT, "irradiance and variance outputs need the same row stride");
            }
            fc_hdr_stats st{};
            char err[512] = "";
            fc_result rc;
            {
                nb::gil_scoped_release release;
                rc = fc_hdr_merge(&cal.c, f.data(), static_cast<uint32_t>(f.size()), &opt, irr.data, var.data,
                                  irr.stride, &st, err, sizeof err);
            }
            check(rc, err);
            return std::make_tuple(irr.array, var.array, stats_dict(st));
        },
        nb::arg("calibration"), nb::arg("frames"), nb::arg("exposures"), nb::arg("threads") = 1,
        nb::arg("refinements") = 1, nb::arg("saturation_sigmas") = 3.0, nb::arg("well_exposed_low") = 0.02,
        nb::arg("background") = 0.0, nb::arg("response") = nb::none(), nb::arg("out_irradiance") = nb::none(),
        nb::arg("out_variance") = nb::none(), nb::arg("kernel") = "auto",
        "Inverse-variance merge of a bracket: (irradiance e-/s, variance, stats); kernel auto, portable, avx2 or "
        "avx512");

    m.def(
        "bracket_plan",
        [](Calibration &cal, double phi_lo, double phi_hi, double exposure_min_s, double exposure_max_s,
           uint32_t max_frames, double low, double high) {
            fc_bracket_config cfg;
            fc_bracket_config_default(&cfg);
            cfg.exposure_min_s = exposure_min_s;
            cfg.exposure_max_s = exposure_max_s;
            cfg.max_frames = max_frames;
            cfg.low = low;
            cfg.high = high;
            double t[FC_HDR_MAX_FRAMES];
            uint32_t n = 0;
            int covered = 0;
            check(fc_bracket_plan(&cal.c, &cfg, phi_lo, phi_hi, t, &n, &covered),
                  "bracket: irradiance range, camera limits or targets out of range");
            return std::make_tuple(std::vector<double>(t, t + n), covered != 0);
        },
        nb::arg("calibration"), nb::arg("phi_lo"), nb::arg("phi_hi"), nb::arg("exposure_min_s") = 1e-5,
        nb::arg("exposure_max_s") = 10.0, nb::arg("max_frames") = 8, nb::arg("low") = 0.02, nb::arg("high") = 0.8,
        "Exposures (ascending) exposing [phi_lo, phi_hi] e-/s well, and whether the camera allowed all of it");

    m.def(
        "response_recover",
        [](const Codes &codes, const std::vector<double> &exposures, uint32_t levels, double lambda) {
            if (codes.shape(0) != exposures.size()) {
                fail(FC_ERR_INVALID_ARGUMENT, "codes: one row per exposure");
            }
            std::vector<const uint16_t *> rows;
            for (size_t i = 0; i < codes.shape(0); ++i) {
                rows.push_back(codes.data() + i * codes.shape(1));
            }
            std::vector<double> curve(levels);
            char err[512] = "";
            check(fc_hdr_response_recover(rows.data(), exposures.data(), static_cast<uint32_t>(rows.size()),
                                          static_cast<uint32_t>(codes.shape(1)), levels, lambda, curve.data(), err,
                                          sizeof err),
                  err);
            return curve;
        },
        nb::arg("codes"), nb::arg("exposures"), nb::arg("levels"), nb::arg("smoothness") = 10.0,
        "Debevec-Malik ln f^-1(z) from a (frames x samples) array of raw codes");

    m.def(
        "response_table",
        [](const Curve &curve, uint32_t black, uint32_t white) {
            const uint32_t n = static_cast<uint32_t>(curve.shape(0));
            float *p = new float[n ? n : 1];
            nb::capsule owner(p, [](void *q) noexcept { delete[] static_cast<float *>(q); });
            const fc_result rc = fc_hdr_response_table(curve.data(), n, black, white, p);
            if (rc != FC_OK) {
                check(rc, "response table: black < white < levels and an increasing curve are needed");
            }
            const size_t shape[1] = {n};
            return nb::ndarray<nb::numpy, float, nb::ndim<1>>(p, 1, shape, owner);
        },
        nb::arg("curve"), nb::arg("black"), nb::arg("white"), "Table raw code -> linear DN for hdr_merge(response=)");
}

// The libcamera backend: a C++ shim behind the C camera API (Raw stream role, manual ExposureTime/AnalogueGain
// with AE and AWB off, applied values and the sensor timestamp read back from each request's metadata).
// Builds against libcamera 0.0.3 (Debian bookworm) and newer.
// SPDX-License-Identifier: MIT
#include <fcntl.h>
#include <stdlib.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <libcamera/libcamera.h>

#include "../camera_impl.h"
#include "../format.h"
#include "libcamera_formats.h"
#include "libcamera_module.h"

namespace lc = libcamera;

namespace
{

// libcamera allows one CameraManager per process: share it between handles and listings.
std::mutex g_manager_mutex;
std::weak_ptr<lc::CameraManager> g_manager;

int shared_manager(std::shared_ptr<lc::CameraManager> &out)
{
    std::lock_guard<std::mutex> lock(g_manager_mutex);
    out = g_manager.lock();
    if (out) {
        return 0;
    }
    // libcamera logs INFO lines to stderr by default; keep them out of command output unless asked for.
    setenv("LIBCAMERA_LOG_LEVELS", "*:ERROR", 0);
    auto cm = std::shared_ptr<lc::CameraManager>(new lc::CameraManager(), [](lc::CameraManager *m) {
        m->stop();
        delete m;
    });
    int r = cm->start();
    if (r < 0) {
        return r;
    }
    g_manager = cm;
    out = cm;
    return 0;
}

struct Mapping {
    uint8_t *base = nullptr;
    size_t length = 0;
};

struct Slot {
    std::unique_ptr<lc::Request> request;
    lc::FrameBuffer *buffer = nullptr;
    Mapping map;
    size_t offset = 0;
    std::vector<uint16_t> unpacked;
    bool held = false;
};

struct LcCam {
    std::shared_ptr<lc::CameraManager> manager;
    std::shared_ptr<lc::Camera> camera;
    bool acquired = false;
    std::unique_ptr<lc::CameraConfiguration> config;
    std::unique_ptr<lc::FrameBufferAllocator> allocator;
    lc::Stream *stream = nullptr;
    std::vector<Slot> slots;
    fc_camera_format fmt{};
    uint32_t width = 0, height = 0, stride = 0;
    double exposure_us = 0, gain = 1; // exposure 0: not requested, the camera keeps its own
    fc_trigger_mode trigger = FC_TRIGGER_FREE_RUN;
    std::string trigger_param;
    double pulse_offset_us = 0; // PULSE_WIDTH: exposure = pulse width + this (imx296: 14.26 µs)
    // Completion queue (filled on libcamera's thread).
    std::mutex mu;
    std::condition_variable cv;
    std::deque<lc::Request *> done;
    bool streaming = false, gone = false, woken = false;
    int64_t last_seq = -1;

    void on_complete(lc::Request *r)
    {
        std::lock_guard<std::mutex> lock(mu);
        if (r->status() == lc::Request::RequestCancelled) {
            return;
        }
        done.push_back(r);
        cv.notify_all();
    }
    void on_disconnect()
    {
        std::lock_guard<std::mutex> lock(mu);
        gone = true;
        cv.notify_all();
    }
};

LcCam *impl(fc_camera *cam)
{
    return static_cast<LcCam *>(cam->impl);
}

void unmap_all(LcCam *c)
{
    for (Slot &s : c->slots) {
        if (s.map.base) {
            munmap(s.map.base, s.map.length);
        }
    }
    c->slots.clear();
    if (c->allocator && c->stream) {
        c->allocator->free(c->stream);
    }
    c->allocator.reset();
}

void lc_destroy(fc_camera *cam)
{
    LcCam *c = impl(cam);
    if (!c) {
        return;
    }
    if (c->streaming && !c->gone) {
        c->camera->stop();
    }
    unmap_all(c);
    if (c->camera) {
        c->camera->requestCompleted.disconnect(c);
        c->camera->disconnected.disconnect(c);
        if (c->acquired) {
            c->camera->release();
        }
    }
    c->camera.reset();
    delete c;
    cam->impl = nullptr;
}

fc_result lc_formats(fc_camera *cam, fc_camera_format *out, size_t cap, size_t *count)
{
    LcCam *c = impl(cam);
    std::vector<lc::StreamRole> roles{lc::StreamRole::Raw};
    std::unique_ptr<lc::CameraConfiguration> cfg = c->camera->generateConfiguration(roles);
    if (!cfg || cfg->empty()) {
        return fc_camera_fail(cam, FC_ERR_UNSUPPORTED,
                              "offers no Raw stream: its pipeline cannot deliver raw "
                              "sensor data");
    }
    const lc::StreamFormats &formats = cfg->at(0).formats();
    size_t n = 0;
    for (const lc::PixelFormat &pf : formats.pixelformats()) {
        fc_camera_format f;
        if (fc_libcamera_format(pf.fourcc(), pf.modifier(), &f) != 0) {
            continue;
        }
        std::vector<lc::Size> sizes = formats.sizes(pf);
        if (sizes.empty()) {
            lc::SizeRange r = formats.range(pf);
            f.width_min = r.min.width;
            f.width_max = r.max.width;
            f.width_step = std::max(1u, r.hStep);
            f.height_min = r.min.height;
            f.height_max = r.max.height;
            f.height_step = std::max(1u, r.vStep);
            if (n < cap) {
                out[n] = f;
            }
            n++;
            continue;
        }
        for (const lc::Size &s : sizes) {
            f.width_min = f.width_max = s.width;
            f.height_min = f.height_max = s.height;
            if (n < cap) {
                out[n] = f;
            }
            n++;
        }
    }
    *count = n;
    return FC_OK;
}

fc_result lc_ranges(fc_camera *cam, fc_camera_ranges *out)
{
    LcCam *c = impl(cam);
    std::memset(out, 0, sizeof *out);
    const lc::ControlInfoMap &ctrls = c->camera->controls();
    auto e = ctrls.find(&lc::controls::ExposureTime);
    if (e != ctrls.end()) {
        out->exposure_min_us = e->second.min().get<int32_t>();
        out->exposure_max_us = e->second.max().get<int32_t>();
        out->exposure_step_us = 1;
    }
    auto g = ctrls.find(&lc::controls::AnalogueGain);
    if (g != ctrls.end()) {
        out->gain_min = g->second.min().get<float>();
        out->gain_max = g->second.max().get<float>();
    }
    out->trigger_modes = FC_TRIGGER_BIT(FC_TRIGGER_FREE_RUN);
    if (!c->trigger_param.empty()) {
        out->trigger_modes |= FC_TRIGGER_BIT(FC_TRIGGER_PULSE_WIDTH);
    }
    out->max_buffers = 32;
    return FC_OK;
}

// exposure_us 0: not requested (the camera keeps its own).
fc_result check_controls(fc_camera *cam, double exposure_us, double gain)
{
    fc_camera_ranges r;
    lc_ranges(cam, &r);
    LcCam *c = impl(cam);
    if (c->trigger == FC_TRIGGER_PULSE_WIDTH && exposure_us == 0) {
        return fc_camera_fail_pulse_width_unknown(cam);
    }
    if (c->trigger != FC_TRIGGER_PULSE_WIDTH && exposure_us > 0 && r.exposure_max_us <= 0) {
        return fc_camera_fail(cam, FC_ERR_UNSUPPORTED,
                              "'%s' has no ExposureTime control, so an exposure of %g µs "
                              "cannot be set; configure it without an exposure (CLI: omit "
                              "--exposure) to let it run at its own timing",
                              cam->desc.name, exposure_us);
    }
    if (c->trigger != FC_TRIGGER_PULSE_WIDTH && exposure_us > 0 &&
        (exposure_us < r.exposure_min_us || exposure_us > r.exposure_max_us)) {
        return fc_camera_fail(cam, FC_ERR_INVALID_ARGUMENT, "exposure %g µs is outside the camera's range %g .. %g µs",
                              exposure_us, r.exposure_min_us, r.exposure_max_us);
    }
    if (r.gain_max > 0 && (gain < r.gain_min || gain > r.gain_max)) {
        return fc_camera_fail(cam, FC_ERR_INVALID_ARGUMENT, "gain %g is outside the camera's range %g .. %g", gain,
                              r.gain_min, r.gain_max);
    }
    return FC_OK;
}

// The manual controls every request carries.
void fill_controls(LcCam *c, lc::ControlList &list)
{
    const lc::ControlInfoMap &ctrls = c->camera->controls();
    if (ctrls.find(&lc::controls::AeEnable) != ctrls.end()) {
        list.set(lc::controls::AeEnable, false);
    }
    if (ctrls.find(&lc::controls::AwbEnable) != ctrls.end()) {
        list.set(lc::controls::AwbEnable, false);
    }
    if (c->trigger != FC_TRIGGER_PULSE_WIDTH && c->exposure_us > 0 &&
        ctrls.find(&lc::controls::ExposureTime) != ctrls.end()) {
        list.set(lc::controls::ExposureTime, static_cast<int32_t>(std::lround(c->exposure_us)));
    }
    if (ctrls.find(&lc::controls::AnalogueGain) != ctrls.end()) {
        list.set(lc::controls::AnalogueGain, static_cast<float>(c->gain));
    }
}

fc_result write_trigger_param(fc_camera *cam, int value)
{
    LcCam *c = impl(cam);
    if (c->trigger_param.empty()) {
        return FC_OK;
    }
    int fd = open(c->trigger_param.c_str(), O_WRONLY | O_CLOEXEC);
    if (fd < 0) {
        return fc_camera_fail(cam, errno == EACCES ? FC_ERR_ACCESS : FC_ERR_IO,
                              "cannot open %s: %s (it needs root, "
                              "or a udev rule granting write access)",
                              c->trigger_param.c_str(), std::strerror(errno));
    }
    char buf[4];
    int n = std::snprintf(buf, sizeof buf, "%d\n", value);
    ssize_t w = write(fd, buf, static_cast<size_t>(n));
    close(fd);
    if (w != n) {
        return fc_camera_fail(cam, FC_ERR_IO, "writing %s failed", c->trigger_param.c_str());
    }
    return FC_OK;
}

fc_result lc_set_trigger(fc_camera *cam, fc_trigger_mode mode)
{
    LcCam *c = impl(cam);
    if (c->streaming) {
        return fc_camera_fail(cam, FC_ERR_STATE, "the trigger mode of a libcamera camera changes only while stopped");
    }
    if (mode == FC_TRIGGER_EXTERNAL || (mode == FC_TRIGGER_PULSE_WIDTH && c->trigger_param.empty())) {
        return fc_camera_fail(cam, FC_ERR_UNSUPPORTED,
                              "libcamera has no trigger control; %s trigger mode is not "
                              "available%s",
                              fc_trigger_mode_name(mode),
                              mode == FC_TRIGGER_PULSE_WIDTH ? " (for the Pi GS camera add ?trigger_param=/sys/module/"
                                                               "imx296/parameters/trigger_mode to the URI)"
                                                             : "");
    }
    fc_result rc = write_trigger_param(cam, mode == FC_TRIGGER_PULSE_WIDTH ? 1 : 0);
    if (rc == FC_OK) {
        c->trigger = mode;
    }
    return rc;
}

fc_result lc_configure(fc_camera *cam, const fc_camera_config *in, fc_camera_config *applied)
{
    LcCam *c = impl(cam);
    if (c->gone) {
        return fc_camera_fail(cam, FC_ERR_DISCONNECTED, "the camera is gone: reconnect it and open it again");
    }
    fc_result rc = lc_set_trigger(cam, in->trigger);
    if (rc != FC_OK) {
        return rc;
    }
    if ((rc = check_controls(cam, in->exposure_us, in->gain)) != FC_OK) {
        return rc;
    }
    unmap_all(c);
    std::vector<lc::StreamRole> roles{lc::StreamRole::Raw};
    c->config = c->camera->generateConfiguration(roles);
    if (!c->config || c->config->empty()) {
        return fc_camera_fail(cam, FC_ERR_UNSUPPORTED, "offers no Raw stream");
    }
    lc::StreamConfiguration &sc = c->config->at(0);
    if (in->fourcc) {
        uint64_t modifier = 0;
        uint32_t lc_fourcc = 0;
        if (fc_libcamera_fourcc(in->fourcc, &lc_fourcc, &modifier) != 0) {
            char name[8];
            fc_fourcc_name(in->fourcc, name);
            return fc_camera_fail(cam, FC_ERR_UNSUPPORTED, "format %s has no libcamera equivalent", name);
        }
        sc.pixelFormat = lc::PixelFormat(lc_fourcc, modifier);
    }
    if (in->width && in->height) {
        sc.size = lc::Size(in->width, in->height);
    }
    sc.bufferCount = in->buffers;
    const lc::PixelFormat wanted_pf = sc.pixelFormat;
    const lc::Size wanted_size = sc.size;
    lc::CameraConfiguration::Status st = c->config->validate();
    if (st == lc::CameraConfiguration::Invalid) {
        return fc_camera_fail(cam, FC_ERR_UNSUPPORTED, "libcamera rejects the configuration %s %s",
                              wanted_pf.toString().c_str(), wanted_size.toString().c_str());
    }
    if ((in->fourcc && sc.pixelFormat != wanted_pf) || (in->width && sc.size != wanted_size)) {
        return fc_camera_fail(cam, FC_ERR_UNSUPPORTED,
                              "libcamera adjusted %s %s to %s %s: choose a format and size "
                              "from `filtercam camera info`",
                              wanted_pf.toString().c_str(), wanted_size.toString().c_str(),
                              sc.pixelFormat.toString().c_str(), sc.size.toString().c_str());
    }
    if (fc_libcamera_format(sc.pixelFormat.fourcc(), sc.pixelFormat.modifier(), &c->fmt) != 0) {
        return fc_camera_fail(cam, FC_ERR_UNSUPPORTED, "the raw format %s is not one filtercam unpacks",
                              sc.pixelFormat.toString().c_str());
    }
    if (c->camera->configure(c->config.get()) < 0) {
        return fc_camera_fail(cam, FC_ERR_DEVICE, "libcamera could not apply the configuration");
    }
    c->stream = sc.stream();
    c->width = sc.size.width;
    c->height = sc.size.height;
    c->stride = sc.stride;
    c->allocator = std::make_unique<lc::FrameBufferAllocator>(c->camera);
    if (c->allocator->allocate(c->stream) < 0) {
        return fc_camera_fail(cam, FC_ERR_NO_MEMORY, "could not allocate the frame buffers");
    }
    for (const std::unique_ptr<lc::FrameBuffer> &fb : c->allocator->buffers(c->stream)) {
        Slot s;
        s.buffer = fb.get();
        const lc::FrameBuffer::Plane &plane = fb->planes()[0];
        s.offset = plane.offset;
        s.map.length = plane.offset + plane.length;
        void *p = mmap(nullptr, s.map.length, PROT_READ, MAP_SHARED, plane.fd.get(), 0);
        if (p == MAP_FAILED) {
            unmap_all(c);
            return fc_camera_fail(cam, FC_ERR_IO, "mmap of a frame buffer failed: %s", std::strerror(errno));
        }
        s.map.base = static_cast<uint8_t *>(p);
        if (c->fmt.packing == FC_PACKING_MIPI) {
            s.unpacked.resize(static_cast<size_t>(c->width) * c->height);
        }
        s.request = c->camera->createRequest(c->slots.size());
        if (!s.request || s.request->addBuffer(c->stream, fb.get()) < 0) {
            munmap(p, s.map.length);
            unmap_all(c);
            return fc_camera_fail(cam, FC_ERR_DEVICE, "could not create a capture request");
        }
        c->slots.push_back(std::move(s));
    }
    c->exposure_us = in->exposure_us;
    c->gain = in->gain;
    applied->fourcc = c->fmt.fourcc;
    applied->width = c->width;
    applied->height = c->height;
    applied->buffers = static_cast<uint32_t>(c->slots.size());
    return FC_OK;
}

fc_result lc_set_exposure(fc_camera *cam, double exposure_us)
{
    fc_result rc = check_controls(cam, exposure_us, impl(cam)->gain);
    if (rc == FC_OK) {
        impl(cam)->exposure_us = exposure_us; // carried by every request queued from now on
    }
    return rc;
}

fc_result lc_set_gain(fc_camera *cam, double gain)
{
    fc_result rc = check_controls(cam, impl(cam)->exposure_us, gain);
    if (rc == FC_OK) {
        impl(cam)->gain = gain;
    }
    return rc;
}

fc_result queue(fc_camera *cam, Slot &s)
{
    LcCam *c = impl(cam);
    s.request->reuse(lc::Request::ReuseBuffers);
    fill_controls(c, s.request->controls());
    if (c->camera->queueRequest(s.request.get()) < 0) {
        return fc_camera_fail(cam, c->gone ? FC_ERR_DISCONNECTED : FC_ERR_DEVICE, "libcamera refused a request");
    }
    return FC_OK;
}

fc_result lc_start(fc_camera *cam)
{
    LcCam *c = impl(cam);
    lc::ControlList initial(c->camera->controls());
    fill_controls(c, initial);
    if (c->camera->start(&initial) < 0) {
        return fc_camera_fail(cam, FC_ERR_DEVICE, "libcamera could not start it");
    }
    {
        std::lock_guard<std::mutex> lock(c->mu);
        c->done.clear();
        c->streaming = true;
        c->woken = false;
        c->last_seq = -1;
    }
    for (Slot &s : c->slots) {
        if (s.held) {
            continue;
        }
        fc_result rc = queue(cam, s);
        if (rc != FC_OK) {
            return rc;
        }
    }
    return FC_OK;
}

fc_result lc_stop(fc_camera *cam)
{
    LcCam *c = impl(cam);
    {
        std::lock_guard<std::mutex> lock(c->mu);
        c->streaming = false;
    }
    if (!c->gone && c->camera->stop() < 0) {
        return fc_camera_fail(cam, FC_ERR_DEVICE, "libcamera could not stop it");
    }
    std::lock_guard<std::mutex> lock(c->mu);
    c->done.clear(); // completed but not dequeued: discarded like a V4L2 STREAMOFF
    return FC_OK;
}

fc_result lc_dequeue(fc_camera *cam, int timeout_ms, fc_camera_frame *out)
{
    LcCam *c = impl(cam);
    std::unique_lock<std::mutex> lock(c->mu);
    auto ready = [c] { return !c->done.empty() || c->gone || c->woken || !c->streaming; };
    if (timeout_ms < 0) {
        c->cv.wait(lock, ready);
    } else if (!c->cv.wait_for(lock, std::chrono::milliseconds(timeout_ms), ready)) {
        return fc_camera_fail(cam, FC_ERR_TIMEOUT, "no frame within %d ms", timeout_ms);
    }
    if (c->gone) {
        return fc_camera_fail(cam, FC_ERR_DISCONNECTED,
                              "the camera is gone (unplugged?): reconnect it and open it "
                              "again");
    }
    if (c->woken) {
        c->woken = false;
        return fc_camera_fail(cam, FC_ERR_INTERRUPTED, "interrupted while waiting for a frame");
    }
    if (c->done.empty()) {
        return fc_camera_fail(cam, FC_ERR_STATE, "stopped while waiting for a frame");
    }
    lc::Request *r = c->done.front();
    c->done.pop_front();
    lock.unlock();
    Slot &s = c->slots[r->cookie()];
    s.held = true;
    const lc::FrameMetadata &md = s.buffer->metadata();
    int64_t seq = 0;
    out->info.dropped_before =
        fc_camera_sequence_step(&c->last_seq, static_cast<int64_t>(md.sequence), &seq, &out->info.renumbered);
    out->info.sequence = static_cast<uint64_t>(seq);
    out->info.error = md.status != lc::FrameMetadata::FrameSuccess;
    const lc::ControlList &meta = r->metadata();
    auto ts = meta.get(lc::controls::SensorTimestamp);
    out->info.timestamp_ns = ts ? *ts : static_cast<int64_t>(md.timestamp);
    auto exp = meta.get(lc::controls::ExposureTime);
    // Only what the pipeline reports (or the pulse the controller fires) is an applied exposure.
    out->info.exposure_known = c->trigger == FC_TRIGGER_PULSE_WIDTH || exp;
    out->info.exposure_us =
        c->trigger == FC_TRIGGER_PULSE_WIDTH ? c->exposure_us + c->pulse_offset_us : (exp ? *exp : NAN);
    auto gain = meta.get(lc::controls::AnalogueGain);
    out->info.gain = gain ? *gain : c->gain;
    auto black = meta.get(lc::controls::SensorBlackLevels);
    // SensorBlackLevels are on a 16-bit scale.
    out->info.black_level = black ? (*black)[0] / static_cast<double>(1u << (16 - c->fmt.bits)) : 0.0;
    out->info.bits = c->fmt.bits;
    out->info.white_level = (1u << c->fmt.bits) - 1u;
    out->width = c->width;
    out->height = c->height;
    out->sample = c->fmt.sample;
    out->format = c->fmt;
    out->slot = static_cast<uint32_t>(r->cookie());
    const uint8_t *base = s.map.base + s.offset;
    if (c->fmt.packing == FC_PACKING_MIPI) {
        for (uint32_t y = 0; y < c->height; y++) {
            fc_unpack_mipi_row(c->fmt.bits, base + static_cast<size_t>(y) * c->stride,
                               s.unpacked.data() + static_cast<size_t>(y) * c->width, c->width);
        }
        out->data = s.unpacked.data();
        out->stride = static_cast<size_t>(c->width) * 2;
        out->zero_copy = 0;
    } else {
        out->data = base;
        out->stride = c->stride;
        out->zero_copy = 1;
    }
    out->bytes = out->stride * (c->height - 1) + static_cast<size_t>(c->width) * fc_format_sample_bytes(&c->fmt);
    return FC_OK;
}

fc_result lc_release(fc_camera *cam, uint32_t slot)
{
    LcCam *c = impl(cam);
    if (slot >= c->slots.size() || !c->slots[slot].held) {
        return fc_camera_fail(cam, FC_ERR_INVALID_ARGUMENT, "buffer %u is not held by the caller", slot);
    }
    c->slots[slot].held = false;
    bool streaming;
    {
        std::lock_guard<std::mutex> lock(c->mu);
        streaming = c->streaming && !c->gone;
    }
    return streaming ? queue(cam, c->slots[slot]) : FC_OK;
}

void lc_interrupt(fc_camera *cam)
{
    LcCam *c = impl(cam);
    std::lock_guard<std::mutex> lock(c->mu);
    c->woken = true;
    c->cv.notify_all();
}

const fc_camera_ops k_ops = {
    lc_destroy, lc_formats, lc_ranges,  lc_configure, lc_set_exposure, lc_set_gain, lc_set_trigger,
    lc_start,   lc_stop,    lc_dequeue, lc_release,   lc_interrupt,    nullptr,
};

fc_result manager_or_fail(fc_camera *cam, std::shared_ptr<lc::CameraManager> &cm)
{
    int r = shared_manager(cm);
    if (r < 0) {
        return fc_camera_fail(cam, FC_ERR_IO, "libcamera's camera manager did not start: %s", std::strerror(-r));
    }
    return FC_OK;
}

fc_result parse_option(fc_camera *cam, const char *key, const char *value, void *ctx)
{
    LcCam *c = static_cast<LcCam *>(ctx);
    if (std::strcmp(key, "trigger_param") == 0) {
        c->trigger_param = value;
        return FC_OK;
    }
    if (std::strcmp(key, "pulse_offset_us") == 0) {
        return fc_camera_option_double(cam, key, value, &c->pulse_offset_us);
    }
    return fc_camera_fail(cam, FC_ERR_INVALID_ARGUMENT,
                          "unknown libcamera option '%s' (known: trigger_param, "
                          "pulse_offset_us)",
                          key);
}

} // namespace

extern "C" uint32_t fc_libcamera_module_abi(void)
{
    return FC_LIBCAMERA_MODULE_ABI;
}

extern "C" fc_result fc_libcamera_module_open(fc_camera *cam, const char *rest)
{
    std::string spec(rest);
    std::string options;
    const size_t q = spec.find('?');
    if (q != std::string::npos) {
        options = spec.substr(q + 1);
        spec.resize(q);
    }
    if (spec.empty()) {
        return fc_camera_fail(cam, FC_ERR_INVALID_ARGUMENT,
                              "write the camera's id or index after libcamera:, e.g. "
                              "libcamera:0");
    }
    auto *c = new (std::nothrow) LcCam();
    if (!c) {
        return fc_camera_fail(cam, FC_ERR_NO_MEMORY, "out of memory");
    }
    cam->ops = &k_ops;
    cam->impl = c;
    fc_result rc = fc_camera_parse_options(cam, options.empty() ? nullptr : options.c_str(), parse_option, c);
    if (rc != FC_OK) {
        return rc;
    }
    rc = manager_or_fail(cam, c->manager);
    if (rc != FC_OK) {
        return rc;
    }
    std::vector<std::shared_ptr<lc::Camera>> cams = c->manager->cameras();
    const bool is_index = spec.find_first_not_of("0123456789") == std::string::npos;
    if (is_index) {
        const unsigned long idx = std::stoul(spec);
        if (idx < cams.size()) {
            c->camera = cams[idx];
        }
    } else {
        c->camera = c->manager->get(spec);
    }
    if (!c->camera) {
        return fc_camera_fail(cam, FC_ERR_NO_DEVICE,
                              "no such libcamera camera (%zu camera%s found); is it connected "
                              "and enabled (dtoverlay on a Raspberry Pi)? `filtercam camera "
                              "list` shows the cameras present",
                              cams.size(), cams.size() == 1 ? "" : "s");
    }
    if (c->camera->acquire() < 0) {
        return fc_camera_fail(cam, FC_ERR_BUSY, "the camera is in use by another program; close it and try again");
    }
    c->acquired = true;
    c->camera->requestCompleted.connect(c, &LcCam::on_complete);
    c->camera->disconnected.connect(c, &LcCam::on_disconnect);
    auto model = c->camera->properties().get(lc::properties::Model);
    std::snprintf(cam->desc.name, sizeof cam->desc.name, "%s", model ? model->c_str() : "libcamera camera");
    std::snprintf(cam->desc.driver, sizeof cam->desc.driver, "libcamera");
    std::snprintf(cam->desc.bus, sizeof cam->desc.bus, "%s", c->camera->id().c_str());
    return FC_OK;
}

extern "C" fc_result fc_libcamera_module_list(fc_camera_desc *out, size_t cap, size_t *count, char *err, size_t errlen)
{
    *count = 0;
    std::shared_ptr<lc::CameraManager> cm;
    int r = shared_manager(cm);
    if (r < 0) {
        if (err && errlen) {
            std::snprintf(err, errlen, "libcamera's camera manager did not start (%s): its cameras are not listed",
                          std::strerror(-r));
        }
        return FC_ERR_IO;
    }
    size_t n = 0;
    for (const std::shared_ptr<lc::Camera> &camera : cm->cameras()) {
        if (n < cap) {
            fc_camera_desc &d = out[n];
            std::memset(&d, 0, sizeof d);
            std::snprintf(d.uri, sizeof d.uri, "libcamera:%s", camera->id().c_str());
            auto model = camera->properties().get(lc::properties::Model);
            std::snprintf(d.name, sizeof d.name, "%s", model ? model->c_str() : "libcamera camera");
            std::snprintf(d.driver, sizeof d.driver, "libcamera");
            std::snprintf(d.bus, sizeof d.bus, "%s", camera->id().c_str());
            d.backend = FC_CAMERA_LIBCAMERA;
        }
        n++;
    }
    *count = n;
    return FC_OK;
}

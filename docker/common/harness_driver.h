// Shared I/O of the harness's C++ drivers (ORB-SLAM2, DSO, LSD-SLAM, SVO): the canonical sequence layout in,
// the driver output contract out. C++11 and the standard library only, so that every driver compiles it with
// exactly its system's flags (-std=c++0x/c++11, -march, -DENABLE_SSE).
//
// Input:  DIR/images/*.png|*.jpg (sorted by name) and DIR/times.txt (one timestamp in seconds per line).
// Output (all in the working directory given as out=DIR):
//   driver_frames.csv  index,timestamp,state,segment,n_tracked_points,process_ms,tx,ty,tz,qx,qy,qz,qw
//                      (world-from-camera pose, empty when no valid pose; one row per frame, flushed)
//   keyframes.tum      t tx ty tz qx qy qz qw (world-from-camera)
//   points.ply         binary little-endian PLY, float x y z [uchar red green blue]
#ifndef HARNESS_DRIVER_H
#define HARNESS_DRIVER_H

#include <dirent.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

namespace harness {

// --- options: key=value arguments ------------------------------------------------------------------------------

class Options {
public:
    Options(int argc, char** argv) {
        for (int i = 1; i < argc; ++i) {
            std::string a(argv[i]);
            size_t eq = a.find('=');
            if (eq == std::string::npos || eq == 0)
                throw std::runtime_error("argument '" + a + "' is not key=value");
            values_[a.substr(0, eq)] = a.substr(eq + 1);
        }
    }
    bool has(const std::string& key) const { return values_.count(key) > 0; }
    std::string str(const std::string& key) const {
        std::map<std::string, std::string>::const_iterator it = values_.find(key);
        if (it == values_.end()) throw std::runtime_error("missing required argument " + key + "=...");
        used_.push_back(key);
        return it->second;
    }
    std::string str(const std::string& key, const std::string& def) const { return has(key) ? str(key) : def; }
    double num(const std::string& key, double def) const {
        if (!has(key)) return def;
        std::string v = str(key);
        char* end = 0;
        double d = std::strtod(v.c_str(), &end);
        if (end == v.c_str() || *end != '\0') throw std::runtime_error("argument " + key + "=" + v + " is not a number");
        return d;
    }
    int integer(const std::string& key, int def) const {
        double d = num(key, def);
        if (d != std::floor(d)) throw std::runtime_error("argument " + key + " must be an integer");
        return static_cast<int>(d);
    }
    bool flag(const std::string& key, bool def) const {
        if (!has(key)) return def;
        std::string v = str(key);
        if (v == "1" || v == "true") return true;
        if (v == "0" || v == "false") return false;
        throw std::runtime_error("argument " + key + "=" + v + " must be 0/1/true/false");
    }
    // Keys given but never read: a typo in a parameter name must not pass silently.
    std::vector<std::string> unused() const {
        std::vector<std::string> out;
        for (std::map<std::string, std::string>::const_iterator it = values_.begin(); it != values_.end(); ++it)
            if (std::find(used_.begin(), used_.end(), it->first) == used_.end()) out.push_back(it->first);
        return out;
    }
    void check_all_used() const {
        std::vector<std::string> u = unused();
        if (!u.empty()) throw std::runtime_error("unknown argument " + u[0]);
    }

private:
    std::map<std::string, std::string> values_;
    mutable std::vector<std::string> used_;
};

// --- input: the canonical layout -------------------------------------------------------------------------------

struct Sequence {
    std::vector<std::string> images;  // absolute or DIR-relative paths, sorted
    std::vector<double> timestamps_s;
};

inline bool has_image_suffix(const std::string& name) {
    std::string n = name;
    std::transform(n.begin(), n.end(), n.begin(), ::tolower);
    const char* sfx[] = {".png", ".jpg", ".jpeg", ".pgm"};
    for (int i = 0; i < 4; ++i) {
        std::string s(sfx[i]);
        if (n.size() > s.size() && n.compare(n.size() - s.size(), s.size(), s) == 0) return true;
    }
    return false;
}

inline Sequence read_canonical(const std::string& dir) {
    Sequence seq;
    std::string img_dir = dir + "/images";
    DIR* d = opendir(img_dir.c_str());
    if (!d) throw std::runtime_error("cannot open image directory " + img_dir);
    std::vector<std::string> names;
    while (struct dirent* e = readdir(d)) {
        std::string n(e->d_name);
        if (n[0] != '.' && has_image_suffix(n)) names.push_back(n);
    }
    closedir(d);
    std::sort(names.begin(), names.end());
    for (size_t i = 0; i < names.size(); ++i) seq.images.push_back(img_dir + "/" + names[i]);
    std::ifstream tf((dir + "/times.txt").c_str());
    if (!tf) throw std::runtime_error("cannot open " + dir + "/times.txt");
    std::string line;
    int lineno = 0;
    while (std::getline(tf, line)) {
        ++lineno;
        size_t b = line.find_first_not_of(" \t\r");
        if (b == std::string::npos || line[b] == '#') continue;
        std::istringstream ss(line.substr(b));
        double t;
        if (!(ss >> t)) {
            std::ostringstream msg;
            msg << dir << "/times.txt line " << lineno << ": not a timestamp";
            throw std::runtime_error(msg.str());
        }
        seq.timestamps_s.push_back(t);
    }
    if (seq.images.empty()) throw std::runtime_error("no images in " + img_dir);
    if (seq.images.size() != seq.timestamps_s.size()) {
        std::ostringstream msg;
        msg << img_dir << ": " << seq.images.size() << " images but " << seq.timestamps_s.size() << " timestamps";
        throw std::runtime_error(msg.str());
    }
    return seq;
}

// --- poses -----------------------------------------------------------------------------------------------------

// A rigid (or similarity, scale folded into the rotation block and removed) world-from-camera transform.
struct Pose {
    double R[3][3];
    double t[3];
};

// Row-major 4x4 (or 3x4) world-from-camera matrix -> Pose; a scaled rotation (Sim(3)) is normalised.
inline Pose pose_from_rowmajor(const double* m) {
    Pose p;
    double s = std::cbrt(m[0] * (m[5] * m[10] - m[6] * m[9]) - m[1] * (m[4] * m[10] - m[6] * m[8]) +
                         m[2] * (m[4] * m[9] - m[5] * m[8]));
    if (!(s > 0)) s = 1.0;
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) p.R[r][c] = m[r * 4 + c] / s;
        p.t[r] = m[r * 4 + 3];
    }
    return p;
}

// Inverse of a camera-from-world row-major 4x4 matrix (what ORB-SLAM returns as Tcw) as a world-from-camera Pose.
inline Pose pose_from_inverse_rowmajor(const double* m) {
    double inv[16];
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) inv[r * 4 + c] = m[c * 4 + r];
        inv[r * 4 + 3] = -(m[0 * 4 + r] * m[3] + m[1 * 4 + r] * m[7] + m[2 * 4 + r] * m[11]);
    }
    inv[12] = inv[13] = inv[14] = 0;
    inv[15] = 1;
    return pose_from_rowmajor(inv);
}

// Quaternion (x, y, z, w), w >= 0, from a rotation matrix.
inline void quaternion_xyzw(const double R[3][3], double q[4]) {
    double tr = R[0][0] + R[1][1] + R[2][2];
    if (tr > 0) {
        double s = std::sqrt(tr + 1.0) * 2;
        q[3] = 0.25 * s;
        q[0] = (R[2][1] - R[1][2]) / s;
        q[1] = (R[0][2] - R[2][0]) / s;
        q[2] = (R[1][0] - R[0][1]) / s;
    } else if (R[0][0] > R[1][1] && R[0][0] > R[2][2]) {
        double s = std::sqrt(1.0 + R[0][0] - R[1][1] - R[2][2]) * 2;
        q[3] = (R[2][1] - R[1][2]) / s;
        q[0] = 0.25 * s;
        q[1] = (R[0][1] + R[1][0]) / s;
        q[2] = (R[0][2] + R[2][0]) / s;
    } else if (R[1][1] > R[2][2]) {
        double s = std::sqrt(1.0 + R[1][1] - R[0][0] - R[2][2]) * 2;
        q[3] = (R[0][2] - R[2][0]) / s;
        q[0] = (R[0][1] + R[1][0]) / s;
        q[1] = 0.25 * s;
        q[2] = (R[1][2] + R[2][1]) / s;
    } else {
        double s = std::sqrt(1.0 + R[2][2] - R[0][0] - R[1][1]) * 2;
        q[3] = (R[1][0] - R[0][1]) / s;
        q[0] = (R[0][2] + R[2][0]) / s;
        q[1] = (R[1][2] + R[2][1]) / s;
        q[2] = 0.25 * s;
    }
    double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    double sign = q[3] < 0 ? -1.0 : 1.0;
    for (int i = 0; i < 4; ++i) q[i] = sign * q[i] / n;
}

inline bool pose_finite(const Pose& p) {
    for (int r = 0; r < 3; ++r) {
        if (!std::isfinite(p.t[r])) return false;
        for (int c = 0; c < 3; ++c)
            if (!std::isfinite(p.R[r][c])) return false;
    }
    return true;
}

// --- output ----------------------------------------------------------------------------------------------------

enum class State { not_initialised, ok, recently_lost, lost };

inline const char* state_name(State s) {
    switch (s) {
        case State::not_initialised: return "not_initialised";
        case State::ok: return "ok";
        case State::recently_lost: return "recently_lost";
        case State::lost: return "lost";
    }
    return "lost";
}

// driver_frames.csv, one row per frame, flushed after every row so a crash keeps everything before it.
class FramesWriter {
public:
    explicit FramesWriter(const std::string& path) : f_(std::fopen(path.c_str(), "w")) {
        if (!f_) throw std::runtime_error("cannot write " + path);
        std::fputs("index,timestamp,state,segment,n_tracked_points,process_ms,tx,ty,tz,qx,qy,qz,qw\n", f_);
        std::fflush(f_);
    }
    ~FramesWriter() { if (f_) std::fclose(f_); }
    void write(int index, double timestamp_s, State state, int segment, int n_tracked_points, double process_ms,
               const Pose* pose_world_from_cam) {
        std::fprintf(f_, "%d,%.9f,%s,%d,%d,%.3f,", index, timestamp_s, state_name(state), segment, n_tracked_points,
                     process_ms);
        if (pose_world_from_cam && pose_finite(*pose_world_from_cam)) {
            double q[4];
            quaternion_xyzw(pose_world_from_cam->R, q);
            const double* t = pose_world_from_cam->t;
            std::fprintf(f_, "%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g\n", t[0], t[1], t[2], q[0], q[1], q[2], q[3]);
        } else {
            std::fputs(",,,,,,\n", f_);
        }
        std::fflush(f_);
    }

private:
    FramesWriter(const FramesWriter&);
    FramesWriter& operator=(const FramesWriter&);
    std::FILE* f_;
};

struct StampedPose {
    double t;
    Pose pose;
};

inline void write_tum(const std::string& path, const std::vector<StampedPose>& poses) {
    std::FILE* f = std::fopen(path.c_str(), "w");
    if (!f) throw std::runtime_error("cannot write " + path);
    for (size_t i = 0; i < poses.size(); ++i) {
        if (!pose_finite(poses[i].pose)) continue;
        double q[4];
        quaternion_xyzw(poses[i].pose.R, q);
        const double* t = poses[i].pose.t;
        std::fprintf(f, "%.9f %.9g %.9g %.9g %.9g %.9g %.9g %.9g\n", poses[i].t, t[0], t[1], t[2], q[0], q[1], q[2],
                     q[3]);
    }
    std::fclose(f);
}

struct Point {
    float x, y, z;
    unsigned char r, g, b;
};

// Binary little-endian PLY with colours; non-finite points are dropped. Returns the number written.
inline size_t write_ply(const std::string& path, const std::vector<Point>& pts) {
    std::vector<Point> ok;
    ok.reserve(pts.size());
    for (size_t i = 0; i < pts.size(); ++i)
        if (std::isfinite(pts[i].x) && std::isfinite(pts[i].y) && std::isfinite(pts[i].z)) ok.push_back(pts[i]);
    std::FILE* f = std::fopen(path.c_str(), "wb");
    if (!f) throw std::runtime_error("cannot write " + path);
    std::fprintf(f,
                 "ply\nformat binary_little_endian 1.0\nelement vertex %zu\nproperty float x\nproperty float y\n"
                 "property float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n",
                 ok.size());
    for (size_t i = 0; i < ok.size(); ++i) {
        float xyz[3] = {ok[i].x, ok[i].y, ok[i].z};
        unsigned char rgb[3] = {ok[i].r, ok[i].g, ok[i].b};
        std::fwrite(xyz, sizeof(float), 3, f);  // x86/ARM little-endian hosts
        std::fwrite(rgb, 1, 3, f);
    }
    std::fclose(f);
    return ok.size();
}

// Milliseconds since `start` on the steady clock.
inline double ms_since(const std::chrono::steady_clock::time_point& start) {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
}

// --- pacing ----------------------------------------------------------------------------------------------------

// How frames are fed. lockstep: the next frame goes in only when the system has finished with the previous one,
// back end included (each driver says what "finished" means for its system), so a run's outcome does not depend
// on the machine's speed or load. realtime: the frame interval of the sequence is waited out (times `speed`), as
// the systems' own examples do, plus at least idle_ratio x the frame's processing time.
enum class Pacing { lockstep, realtime };

inline Pacing parse_pacing(const std::string& s) {
    if (s == "lockstep") return Pacing::lockstep;
    if (s == "realtime") return Pacing::realtime;
    throw std::runtime_error("argument pacing=" + s + " must be lockstep or realtime");
}

inline const char* pacing_name(Pacing p) { return p == Pacing::lockstep ? "lockstep" : "realtime"; }

// Lockstep waits: polls `idle()` every 0.5 ms until it holds, at most max_s seconds (a back end that never becomes
// idle must not hang the run: the give-up is counted and reported). Accumulates the seconds waited.
struct IdleWait {
    double waited_s = 0.0;
    int gave_up = 0;
    template <class Idle>
    void operator()(Idle idle, double max_s = 60.0) {
        std::chrono::steady_clock::time_point t0 = std::chrono::steady_clock::now();
        while (!idle()) {
            if (ms_since(t0) > max_s * 1000.0) {
                ++gave_up;
                break;
            }
            std::this_thread::sleep_for(std::chrono::microseconds(500));
        }
        waited_s += ms_since(t0) / 1000.0;
    }
    // The driver's closing line about pacing (parsed by nothing; for the log).
    std::string summary(Pacing p) const {
        std::ostringstream o;
        o << "harness: pacing " << pacing_name(p) << ", " << waited_s << " s waited between frames";
        if (gave_up) o << ", " << gave_up << " lockstep waits gave up after 60 s";
        return o.str();
    }
};

// Realtime pacing after frame i (started at `frame_start`, processed in `process_ms`): sleep until the next frame
// is due at `speed` x real time, and at least idle_ratio x process_ms. Returns the seconds slept.
inline double wait_realtime(const Sequence& seq, size_t i, const std::chrono::steady_clock::time_point& frame_start,
                            double process_ms, double speed, double idle_ratio) {
    if (i + 1 >= seq.timestamps_s.size()) return 0.0;
    double interval = speed > 0 ? (seq.timestamps_s[i + 1] - seq.timestamps_s[i]) / speed : 0.0;
    double wait = std::max(interval - ms_since(frame_start) / 1000.0, idle_ratio * process_ms / 1000.0);
    if (wait <= 0) return 0.0;
    std::this_thread::sleep_for(std::chrono::duration<double>(wait));
    return wait;
}

// Reads pacing=, speed= and idle_ratio= (speed and idle_ratio only with realtime pacing).
struct PacingOptions {
    Pacing pacing;
    double speed, idle_ratio;
    explicit PacingOptions(const Options& opt)
        : pacing(parse_pacing(opt.str("pacing", "lockstep"))), speed(1.0), idle_ratio(0.0) {
        if (pacing == Pacing::realtime) {
            speed = opt.num("speed", 1.0);
            idle_ratio = opt.num("idle_ratio", 0.0);
        } else if (opt.has("speed") || opt.has("idle_ratio")) {
            throw std::runtime_error("speed= and idle_ratio= apply to pacing=realtime only");
        }
        if (speed < 0 || idle_ratio < 0) throw std::runtime_error("speed and idle_ratio must be >= 0");
    }
};

// Tracks map resets: call with "initialised" after each frame; returns the segment id (0 for the first map,
// incremented when the system starts a new map after having been initialised).
class SegmentCounter {
public:
    SegmentCounter() : segment_(0), was_initialised_(false), reset_pending_(false) {}
    int update(bool initialised_now) {
        if (was_initialised_ && !initialised_now) reset_pending_ = true;
        if (initialised_now && reset_pending_) {
            ++segment_;
            reset_pending_ = false;
        }
        if (initialised_now) was_initialised_ = true;
        if (!initialised_now && reset_pending_) was_initialised_ = false;
        return segment_;
    }
    // Called by systems that report a reset explicitly.
    void reset() { reset_pending_ = true; was_initialised_ = false; }
    int segment() const { return segment_; }

private:
    int segment_;
    bool was_initialised_;
    bool reset_pending_;
};

}  // namespace harness

#endif  // HARNESS_DRIVER_H

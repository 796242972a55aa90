// harness-dso-driver: DSO on a canonical sequence, headless.
//   harness-dso-driver input=DIR calib=camera.txt out=DIR [preset=0..3] [mode=1|2] [nomt=0|1]
//                      [point_density=N] [immature_density=N] [pacing=lockstep|realtime] [speed=1] [idle_ratio=0]
// pacing=lockstep (default): FullSystem::linearizeOperation, DSO's own sequential mode (main_dso_pangolin.cpp with
// playbackSpeed 0): addActiveFrame returns after the frame's tracking and mapping. pacing=realtime: mapping in its
// own thread (linearizeOperation false) and frames played at speed x their timestamps, skipping a frame that is
// more than 0.5 s late (upstream's SKIPFRAME; recorded without a pose), as main_dso_pangolin.cpp with
// playbackSpeed > 0; idle_ratio > 0 also leaves the mapping thread idle_ratio x each frame's tracking time (the
// schedule moves on by as much, so that pause never makes a frame late).
// Per-frame poses come from Output3DWrapper::publishCamPose, map points from publishKeyframes (marginalised
// keyframes; the keyframes still active at the end are added from their last publication). Also writes DSO's
// own result.txt (printResult).
#include <iostream>
#include <map>

#include <opencv2/imgcodecs.hpp>

#include "FullSystem/FullSystem.h"
#include "FullSystem/HessianBlocks.h"
#include "IOWrapper/Output3DWrapper.h"
#include "util/FrameShell.h"
#include "util/ImageAndExposure.h"
#include "util/MinimalImage.h"
#include "util/Undistort.h"
#include "util/globalCalib.h"
#include "util/settings.h"

#include "harness_driver.h"

using namespace dso;

static harness::Pose to_pose(const SE3& camToWorld) {
    Eigen::Matrix<double, 4, 4> m = camToWorld.matrix();
    double rm[16];
    for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) rm[r * 4 + c] = m(r, c);
    return harness::pose_from_rowmajor(rm);
}

struct KeyframeRecord {
    double t;
    harness::Pose pose;
    std::vector<harness::Point> points;
};

class Recorder : public IOWrap::Output3DWrapper {
public:
    Recorder() : last_id(-1), segment(0) {}
    virtual void publishCamPose(FrameShell* frame, CalibHessian* /*HCalib*/) override {
        last_id = frame->incoming_id;
        last_pose = to_pose(frame->camToWorld);
    }
    virtual void publishKeyframes(std::vector<FrameHessian*>& frames, bool final, CalibHessian* HCalib) override {
        boost::unique_lock<boost::mutex> lock(mutex);
        double fxi = 1.0 / HCalib->fxl(), fyi = 1.0 / HCalib->fyl();
        double cxi = -HCalib->cxl() / HCalib->fxl(), cyi = -HCalib->cyl() / HCalib->fyl();
        for (size_t k = 0; k < frames.size(); ++k) {
            FrameHessian* fh = frames[k];
            KeyframeRecord rec;
            rec.t = fh->shell->timestamp;
            rec.pose = to_pose(fh->shell->camToWorld);
            Eigen::Matrix<double, 4, 4> T = fh->shell->camToWorld.matrix();
            const std::vector<PointHessian*>& pts = final ? fh->pointHessiansMarginalized : fh->pointHessians;
            for (size_t j = 0; j < pts.size(); ++j) {
                const PointHessian* p = pts[j];
                if (!(p->idepth_scaled > 0)) continue;
                double depth = 1.0 / p->idepth_scaled;
                double x = (p->u * fxi + cxi) * depth, y = (p->v * fyi + cyi) * depth, z = depth;
                unsigned char g = static_cast<unsigned char>(std::max(0.f, std::min(255.f, p->color[0])));
                harness::Point q = {static_cast<float>(T(0, 0) * x + T(0, 1) * y + T(0, 2) * z + T(0, 3)),
                                    static_cast<float>(T(1, 0) * x + T(1, 1) * y + T(1, 2) * z + T(1, 3)),
                                    static_cast<float>(T(2, 0) * x + T(2, 1) * y + T(2, 2) * z + T(2, 3)), g, g, g};
                rec.points.push_back(q);
            }
            (final ? finalised : active)[segment * 1000000 + fh->shell->id] = rec;  // ids restart after a reset
        }
    }
    int last_id, segment;
    harness::Pose last_pose;
    std::map<int, KeyframeRecord> finalised, active;
    boost::mutex mutex;
};

static void apply_preset(int preset) {
    // settingsDefault() of main_dso_pangolin.cpp, without its real-time pacing (presets 1 and 3)
    if (preset == 0 || preset == 1) {
        setting_desiredImmatureDensity = 1500;
        setting_desiredPointDensity = 2000;
        setting_minFrames = 5;
        setting_maxFrames = 7;
        setting_maxOptIterations = 6;
        setting_minOptIterations = 1;
    } else {
        setting_desiredImmatureDensity = 600;
        setting_desiredPointDensity = 800;
        setting_minFrames = 4;
        setting_maxFrames = 6;
        setting_maxOptIterations = 4;
        setting_minOptIterations = 1;
        benchmarkSetting_width = 424;
        benchmarkSetting_height = 320;
    }
    setting_logStuff = false;
}

int main(int argc, char** argv) {
    try {
        harness::Options opt(argc, argv);
        const std::string calib = opt.str("calib"), out = opt.str("out");
        harness::Sequence seq = harness::read_canonical(opt.str("input"));
        int preset = opt.integer("preset", 0), mode = opt.integer("mode", 1);
        if (preset < 0 || preset > 3) throw std::runtime_error("preset must be 0..3");
        if (mode != 1 && mode != 2) throw std::runtime_error("mode must be 1 (no photometric calibration) or 2");
        apply_preset(preset);
        if (opt.has("point_density")) setting_desiredPointDensity = opt.num("point_density", 2000);
        if (opt.has("immature_density")) setting_desiredImmatureDensity = opt.num("immature_density", 1500);
        multiThreading = !opt.flag("nomt", false);
        const harness::PacingOptions pacing(opt);
        const bool linearize = pacing.pacing == harness::Pacing::lockstep;
        opt.check_all_used();

        disableAllDisplay = true;
        setting_photometricCalibration = 0;
        if (mode == 1) {
            setting_affineOptModeA = 0;
            setting_affineOptModeB = 0;
        } else {
            setting_affineOptModeA = -1;
            setting_affineOptModeB = -1;
            setting_minGradHistAdd = 3;
        }
        setting_debugout_runquiet = true;

        Undistort* undistorter = Undistort::getUndistorterForFile(calib, "", "");
        if (!undistorter) throw std::runtime_error("DSO cannot read the camera file " + calib);
        Eigen::Matrix3f K = undistorter->getK().cast<float>();
        int w = undistorter->getSize()[0], h = undistorter->getSize()[1];
        setGlobalCalib(w, h, K);

        Recorder* rec = new Recorder();
        FullSystem* fs = new FullSystem();
        fs->setGammaFunction(0);
        fs->linearizeOperation = linearize;
        fs->outputWrapper.push_back(rec);

        harness::FramesWriter frames(out + "/driver_frames.csv");
        int segment = 0;
        double slept_s = 0.0;
        int skipped = 0;
        std::chrono::steady_clock::time_point play_start = std::chrono::steady_clock::now();
        for (size_t i = 0; i < seq.images.size(); ++i) {
            if (!linearize && pacing.speed > 0) {  // main_dso_pangolin.cpp: play at the timestamps, skip when late
                double play_at = (seq.timestamps_s[i] - seq.timestamps_s[0]) / pacing.speed;
                double now = harness::ms_since(play_start) / 1000.0;
                if (now < play_at) {
                    std::this_thread::sleep_for(std::chrono::duration<double>(play_at - now));
                    slept_s += play_at - now;
                } else if (now > play_at + 0.5 + 0.1 * (i % 2)) {
                    std::cout << "SKIPFRAME " << i << " (play at " << play_at << ", now it is " << now << ")!"
                              << std::endl;
                    ++skipped;
                    harness::State st = fs->initialized ? harness::State::recently_lost : harness::State::not_initialised;
                    frames.write(static_cast<int>(i), seq.timestamps_s[i], st, segment, 0, 0.0, 0);
                    continue;
                }
            }
            cv::Mat im = cv::imread(seq.images[i], cv::IMREAD_GRAYSCALE);
            if (im.empty()) throw std::runtime_error("cannot read image " + seq.images[i]);
            MinimalImageB minimg(im.cols, im.rows, im.data);
            ImageAndExposure* img = undistorter->undistort<unsigned char>(&minimg, 1.0f, seq.timestamps_s[i]);
            rec->last_id = -1;
            std::chrono::steady_clock::time_point t0 = std::chrono::steady_clock::now();
            fs->addActiveFrame(img, static_cast<int>(i));
            double ms = harness::ms_since(t0);
            delete img;
            if (!linearize && pacing.idle_ratio > 0) {
                double pause = pacing.idle_ratio * ms / 1000.0;
                std::this_thread::sleep_for(std::chrono::duration<double>(pause));
                play_start += std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                    std::chrono::duration<double>(pause));
                slept_s += pause;
            }
            if (fs->initFailed || setting_fullResetRequested) {  // as main_dso_pangolin.cpp: restart the system
                std::cout << "RESETTING!" << std::endl;
                std::vector<IOWrap::Output3DWrapper*> wraps = fs->outputWrapper;
                delete fs;
                fs = new FullSystem();
                fs->setGammaFunction(0);
                fs->linearizeOperation = linearize;
                fs->outputWrapper = wraps;
                setting_fullResetRequested = false;
                ++segment;
                rec->segment = segment;
                frames.write(static_cast<int>(i), seq.timestamps_s[i], harness::State::not_initialised, segment, 0, ms, 0);
                continue;
            }
            if (rec->last_id == static_cast<int>(i)) {
                frames.write(static_cast<int>(i), seq.timestamps_s[i], harness::State::ok, segment, 0, ms, &rec->last_pose);
            } else {
                harness::State st = fs->initialized ? harness::State::recently_lost : harness::State::not_initialised;
                frames.write(static_cast<int>(i), seq.timestamps_s[i], st, segment, 0, ms, 0);
            }
            if (fs->isLost) {  // upstream stops here too ("LOST!!")
                std::cout << "LOST!!" << std::endl;
                break;
            }
        }
        fs->blockUntilMappingIsFinished();
        harness::IdleWait lockstep;  // nothing to wait for in lockstep: addActiveFrame mapped the frame
        lockstep.waited_s = slept_s;
        std::cout << lockstep.summary(pacing.pacing) << ", " << skipped << " frames skipped" << std::endl;
        fs->printResult(out + "/result.txt");

        std::vector<harness::StampedPose> kfs;
        std::vector<harness::Point> pts;
        {
            boost::unique_lock<boost::mutex> lock(rec->mutex);
            std::map<int, KeyframeRecord> all = rec->active;
            for (std::map<int, KeyframeRecord>::iterator it = rec->finalised.begin(); it != rec->finalised.end(); ++it)
                all[it->first] = it->second;
            for (std::map<int, KeyframeRecord>::iterator it = all.begin(); it != all.end(); ++it) {
                harness::StampedPose sp = {it->second.t, it->second.pose};
                kfs.push_back(sp);
                pts.insert(pts.end(), it->second.points.begin(), it->second.points.end());
            }
        }
        harness::write_tum(out + "/keyframes.tum", kfs);
        size_t n = harness::write_ply(out + "/points.ply", pts);
        std::cout << "harness: " << kfs.size() << " keyframes, " << n << " points" << std::endl;
        for (size_t k = 0; k < fs->outputWrapper.size(); ++k) fs->outputWrapper[k]->join();
        delete fs;
        delete rec;
        delete undistorter;
    } catch (const std::exception& e) {
        std::cerr << "harness-dso-driver: error: " << e.what() << std::endl;
        return 2;
    }
    return 0;
}

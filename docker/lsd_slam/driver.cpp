// harness-lsd_slam-driver: LSD-SLAM on a canonical sequence, headless, real timestamps from times.txt.
//   harness-lsd_slam-driver input=DIR calib=calib.cfg out=DIR [kf_usage_weight=3] [kf_dist_weight=4]
//                           [min_use_grad=5] [multithreading=1] [pacing=lockstep|realtime] [speed=1] [idle_ratio=0]
// pacing=lockstep (default): every frame tracked with blockUntilMapped (upstream's _hz:=0: mapping has taken the
// tracked frames), then the driver waits until mapping has taken the keyframe request and the constraint search
// has processed every new keyframe (SlamSystem::harnessBackEndIdle, added by patch.py). pacing=realtime: no
// blocking, the frame interval waited out at speed x real time (upstream's _hz:=N playback).
#include <iostream>
#include <map>

#include <opencv2/imgcodecs.hpp>

#include "DataStructures/Frame.h"
#include "IOWrapper/Output3DWrapper.h"
#include "SlamSystem.h"
#include "util/Undistorter.h"
#include "util/settings.h"

#include "harness_driver.h"

using namespace lsd_slam;

static harness::Pose to_pose(const Sim3& camToWorld) {
    Eigen::Matrix<double, 4, 4> m = camToWorld.matrix();  // scale is folded into the rotation block
    double rm[16];
    for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) rm[r * 4 + c] = m(r, c);
    return harness::pose_from_rowmajor(rm);
}

struct KeyframeRecord {
    Frame* frame;
    double t;
    std::vector<Eigen::Vector3f> points_cam;  // camera-frame points (scaled later by the final Sim3)
    std::vector<unsigned char> grey;
};

class Recorder : public Output3DWrapper {
public:
    Recorder() : last_id(-1), segment(0) {}
    virtual void publishKeyframeGraph(KeyFrameGraph* /*graph*/) {}
    virtual void publishKeyframe(Frame* kf) {
        boost::unique_lock<boost::mutex> lock(mutex);
        KeyframeRecord& rec = keyframes[segment * 1000000 + kf->id()];
        rec.frame = kf;
        rec.t = kf->timestamp();
        rec.points_cam.clear();
        rec.grey.clear();
        const float* idepth = kf->idepth();
        const float* var = kf->idepthVar();
        const float* img = kf->image();
        if (!idepth || !var || !img) return;
        int w = kf->width(), h = kf->height();
        float fxi = kf->fxInv(), fyi = kf->fyInv(), cxi = kf->cxInv(), cyi = kf->cyInv();
        for (int y = 1; y < h - 1; y += 2) {
            for (int x = 1; x < w - 1; x += 2) {
                float id = idepth[x + y * w];
                if (!(id > 0)) continue;
                float depth = 1.0f / id;
                if (depth * depth * depth * depth * var[x + y * w] > 1e-3f) continue;  // viewer's scaledDepthVarTH
                rec.points_cam.push_back(Eigen::Vector3f((x * fxi + cxi) * depth, (y * fyi + cyi) * depth, depth));
                rec.grey.push_back(static_cast<unsigned char>(std::max(0.f, std::min(255.f, img[x + y * w]))));
            }
        }
    }
    virtual void updateImage(unsigned char* /*data*/) {}
    virtual void publishTrackedFrame(Frame* frame) {
        last_id = frame->id();
        last_pose = to_pose(frame->getScaledCamToWorld());
    }
    virtual void publishTrajectory(std::vector<Eigen::Matrix<float, 3, 1>> /*trajectory*/, std::string /*id*/) {}
    virtual void publishTrajectoryIncrement(Eigen::Matrix<float, 3, 1> /*pt*/, std::string /*id*/) {}
    virtual void publishDebugInfo(Eigen::Matrix<float, 20, 1> /*data*/) {}

    int last_id, segment;
    harness::Pose last_pose;
    std::map<int, KeyframeRecord> keyframes;
    boost::mutex mutex;
};

static SlamSystem* make_system(int w, int h, const Sophus::Matrix3f& K, Recorder* rec) {
    SlamSystem* s = new SlamSystem(w, h, K, true);
    s->setVisualization(rec);
    return s;
}

int main(int argc, char** argv) {
    try {
        harness::Options opt(argc, argv);
        const std::string calib = opt.str("calib"), out = opt.str("out");
        harness::Sequence seq = harness::read_canonical(opt.str("input"));
        KFUsageWeight = static_cast<float>(opt.num("kf_usage_weight", 3.0));
        KFDistWeight = static_cast<float>(opt.num("kf_dist_weight", 4.0));
        minUseGrad = static_cast<float>(opt.num("min_use_grad", 5.0));
        multiThreading = opt.flag("multithreading", true);
        const harness::PacingOptions pacing(opt);
        const bool lockstep_pacing = pacing.pacing == harness::Pacing::lockstep;
        opt.check_all_used();
        displayDepthMap = false;  // both default to true and would call cv::imshow
        onSceenInfoDisplay = false;

        Undistorter* undistorter = Undistorter::getUndistorterForFile(calib.c_str());
        if (!undistorter) throw std::runtime_error("LSD-SLAM cannot read the calibration " + calib);
        int w = undistorter->getOutputWidth(), h = undistorter->getOutputHeight();
        int w_in = undistorter->getInputWidth(), h_in = undistorter->getInputHeight();
        if (w % 16 || h % 16) throw std::runtime_error("output size must be multiples of 16 (prepare() crops/resizes)");
        // LSD-SLAM's undistorters keep K TRANSPOSED (both end with K_ = K_.t()): the principal point is at (2,0)
        // and (2,1), as upstream's main_on_images reads it. Reading (0,2)/(1,2) gives cx = cy = 0, and LSD-SLAM
        // then "tracks" every frame with a pose that barely moves.
        const cv::Mat& Kt = undistorter->getK();
        float fx = Kt.at<double>(0, 0), fy = Kt.at<double>(1, 1);
        float cx = Kt.at<double>(2, 0), cy = Kt.at<double>(2, 1);
        if (Kt.at<double>(0, 2) != 0 || Kt.at<double>(1, 2) != 0 || !(cx > 0 && cx < w && cy > 0 && cy < h))
            throw std::runtime_error("unexpected layout of LSD-SLAM's camera matrix (principal point not at (2,0)/(2,1))");
        Sophus::Matrix3f K;
        K << fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0;

        Recorder* rec = new Recorder();
        SlamSystem* slam = make_system(w, h, K, rec);
        harness::FramesWriter frames(out + "/driver_frames.csv");
        cv::Mat undist = cv::Mat(h, w, CV_8U);
        bool initialised = false;
        harness::IdleWait lockstep;
        double slept_s = 0.0;
        for (size_t i = 0; i < seq.images.size(); ++i) {
            cv::Mat im = cv::imread(seq.images[i], cv::IMREAD_GRAYSCALE);
            if (im.empty()) throw std::runtime_error("cannot read image " + seq.images[i]);
            if (im.cols != w_in || im.rows != h_in) throw std::runtime_error("image size differs from the calibration");
            undistorter->undistort(im, undist);
            if (!undist.isContinuous()) undist = undist.clone();
            rec->last_id = -1;
            std::chrono::steady_clock::time_point t0 = std::chrono::steady_clock::now();
            bool just_initialised = !initialised;
            if (!initialised) {
                slam->randomInit(undist.data, seq.timestamps_s[i], static_cast<int>(i));
                initialised = true;
            } else {
                slam->trackFrame(undist.data, static_cast<unsigned int>(i), lockstep_pacing, seq.timestamps_s[i]);
            }
            double ms = harness::ms_since(t0);
            if (fullResetRequested) {  // as main_on_images.cpp
                std::cout << "FULL RESET!" << std::endl;
                delete slam;
                rec->segment += 1;
                slam = make_system(w, h, K, rec);
                fullResetRequested = false;
                initialised = false;
                just_initialised = false;
            }
            // Tracked only when LSD-SLAM itself says so: it published the frame (trackFrame returns before that
            // when relocalising or when it declares the frame lost) and its tracking-is-good state holds after it.
            if (rec->last_id == static_cast<int>(i) && slam->trackingIsGood) {
                frames.write(static_cast<int>(i), seq.timestamps_s[i], harness::State::ok, rec->segment, 0, ms, &rec->last_pose);
            } else if (just_initialised) {  // randomInit's frame is the new map's reference: identity pose
                harness::Pose identity = {{{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}, {0, 0, 0}};
                frames.write(static_cast<int>(i), seq.timestamps_s[i], harness::State::ok, rec->segment, 0, ms, &identity);
            } else {
                frames.write(static_cast<int>(i), seq.timestamps_s[i], harness::State::lost, rec->segment, 0, ms, 0);
            }
            if (lockstep_pacing)
                lockstep([slam]() { return slam->harnessBackEndIdle(); });
            else
                slept_s += harness::wait_realtime(seq, i, t0, ms, pacing.speed, pacing.idle_ratio);
        }
        lockstep.waited_s += slept_s;
        std::cout << lockstep.summary(pacing.pacing) << std::endl;
        slam->finalize();  // "Finalizing Graph ... Done Finalizing Graph.!!": final keyframe poses

        std::vector<harness::StampedPose> kfs;
        std::vector<harness::Point> pts;
        {
            boost::unique_lock<boost::mutex> lock(rec->mutex);
            for (std::map<int, KeyframeRecord>::iterator it = rec->keyframes.begin(); it != rec->keyframes.end(); ++it) {
                if (it->first / 1000000 != rec->segment) continue;  // frames of maps deleted by a reset are gone
                Sim3 T = it->second.frame->getScaledCamToWorld();
                harness::StampedPose sp = {it->second.t, to_pose(T)};
                kfs.push_back(sp);
                for (size_t k = 0; k < it->second.points_cam.size(); ++k) {
                    Eigen::Vector3d pw = T * it->second.points_cam[k].cast<double>();
                    unsigned char g = it->second.grey[k];
                    harness::Point q = {static_cast<float>(pw[0]), static_cast<float>(pw[1]), static_cast<float>(pw[2]), g, g, g};
                    pts.push_back(q);
                }
            }
        }
        harness::write_tum(out + "/keyframes.tum", kfs);
        size_t n = harness::write_ply(out + "/points.ply", pts);
        std::cout << "harness: " << kfs.size() << " keyframes, " << n << " points" << std::endl;
        delete slam;
        delete rec;
        delete undistorter;
    } catch (const std::exception& e) {
        std::cerr << "harness-lsd_slam-driver: error: " << e.what() << std::endl;
        return 2;
    }
    return 0;
}

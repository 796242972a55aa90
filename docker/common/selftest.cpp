// Self-test of harness_driver.h (compiled and run by tests/test_classic_driver_io.py with each system's -std):
// writes the three contract files for a synthetic camera path (Tcw rotating about y, moving along x).
#include "harness_driver.h"
#include <iostream>
int main(int argc, char** argv) {
    try {
        harness::Options opt(argc, argv);
        harness::Sequence seq = harness::read_canonical(opt.str("input"));
        std::string out = opt.str("out");
        double angle = opt.num("angle", 0.3);
        opt.check_all_used();
        harness::FramesWriter fw(out + "/driver_frames.csv");
        harness::SegmentCounter seg;
        std::vector<harness::StampedPose> kfs;
        for (size_t i = 0; i < seq.images.size(); ++i) {
            bool init = i >= 2 && i != 5;
            int s = seg.update(init);
            double a = angle * i;
            double Tcw[16] = {std::cos(a), 0, std::sin(a), 0.1 * i, 0, 1, 0, -0.2, -std::sin(a), 0, std::cos(a), 1.5, 0, 0, 0, 1};
            harness::Pose p = harness::pose_from_inverse_rowmajor(Tcw);
            fw.write(i, seq.timestamps_s[i], init ? harness::State::ok : harness::State::not_initialised, s, 10 * i, 1.5, init ? &p : 0);
            if (init && i % 2 == 0) { harness::StampedPose sp = {seq.timestamps_s[i], p}; kfs.push_back(sp); }
        }
        harness::write_tum(out + "/keyframes.tum", kfs);
        std::vector<harness::Point> pts;
        for (int k = 0; k < 5; ++k) { harness::Point q = {float(k), 2.f * k, -1.f, (unsigned char)(k * 50), 7, 255}; pts.push_back(q); }
        harness::Point bad = {NAN, 0, 0, 0, 0, 0}; pts.push_back(bad);
        harness::write_ply(out + "/points.ply", pts);
    } catch (std::exception& e) { std::cerr << "error: " << e.what() << std::endl; return 2; }
    return 0;
}

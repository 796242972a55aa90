// Headless replacements for ORB-SLAM2's MapDrawer.cc and Viewer.cc (Pangolin/OpenGL code): the library is built
// with ORB_SLAM2_NO_VIEWER and System is always created with bUseViewer=false, so these only have to link.
#include "MapDrawer.h"
#include "Viewer.h"

namespace ORB_SLAM2 {

MapDrawer::MapDrawer(Map* pMap, const string& /*strSettingPath*/) : mpMap(pMap) {}
void MapDrawer::DrawMapPoints() {}
void MapDrawer::DrawKeyFrames(const bool /*bDrawKF*/, const bool /*bDrawGraph*/) {}
void MapDrawer::SetCurrentCameraPose(const cv::Mat& Tcw) {
    unique_lock<mutex> lock(mMutexCamera);
    mCameraPose = Tcw.clone();
}
void MapDrawer::SetReferenceKeyFrame(KeyFrame* /*pKF*/) {}

Viewer::Viewer(System* pSystem, FrameDrawer* pFrameDrawer, MapDrawer* pMapDrawer, Tracking* pTracking,
               const string& /*strSettingPath*/)
    : mpSystem(pSystem), mpFrameDrawer(pFrameDrawer), mpMapDrawer(pMapDrawer), mpTracker(pTracking),
      mbFinishRequested(false), mbFinished(true), mbStopped(true), mbStopRequested(false) {}
void Viewer::Run() { SetFinish(); }
void Viewer::RequestFinish() { unique_lock<mutex> lock(mMutexFinish); mbFinishRequested = true; }
bool Viewer::CheckFinish() { unique_lock<mutex> lock(mMutexFinish); return mbFinishRequested; }
void Viewer::SetFinish() { unique_lock<mutex> lock(mMutexFinish); mbFinished = true; }
bool Viewer::isFinished() { unique_lock<mutex> lock(mMutexFinish); return mbFinished; }
void Viewer::RequestStop() { unique_lock<mutex> lock(mMutexStop); if (!mbStopped) mbStopRequested = true; }
bool Viewer::isStopped() { unique_lock<mutex> lock(mMutexStop); return mbStopped; }
bool Viewer::Stop() { unique_lock<mutex> lock(mMutexStop); if (mbStopRequested) { mbStopped = true; mbStopRequested = false; } return mbStopped; }
void Viewer::Release() { unique_lock<mutex> lock(mMutexStop); mbStopped = false; }

}  // namespace ORB_SLAM2

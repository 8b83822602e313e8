#include "io/arm_pose.hpp"

#include <algorithm>
#include <cmath>

#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>

namespace mien::io {
namespace {

// Upper-arm names as rigs spell them, after bone_key (prefixes gone, lower case, letters and
// digits): Mixamo and Ready Player Me "LeftArm", VRM and Unity "LeftUpperArm", Blender
// "upperarm.L" / "UpperArm_L", Character Creator "L_Upperarm", Unreal "upperarm_l".
const std::vector<std::string> kUpperArm[2] = {
    {"leftarm", "leftupperarm", "upperarml", "upperarmleft", "lupperarm", "larmupper", "leftuparm"},
    {"rightarm", "rightupperarm", "upperarmr", "upperarmright", "rupperarm", "rarmupper", "rightuparm"}};

bool is_below(int node, int ancestor, const std::vector<int>& parent) {
  for (int n = node; n >= 0; n = parent[size_t(n)])
    if (n == ancestor) return true;
  return false;
}

}  // namespace

std::array<int, 2> find_upper_arms(const std::vector<std::string>& keys, std::array<int, 2> vrm) {
  for (int side = 0; side < 2; ++side) {
    if (vrm[size_t(side)] >= 0 && size_t(vrm[size_t(side)]) < keys.size()) continue;
    vrm[size_t(side)] = -1;
    for (size_t n = 0; n < keys.size() && vrm[size_t(side)] < 0; ++n)
      if (std::find(kUpperArm[side].begin(), kUpperArm[side].end(), keys[n]) != kUpperArm[side].end())
        vrm[size_t(side)] = int(n);
  }
  return vrm;
}

std::vector<RestRotation> relax_arms(const std::array<int, 2>& arms, const std::vector<std::string>& names,
                                     const std::vector<std::string>& keys, const std::vector<int>& parent,
                                     std::vector<glm::mat4>& global) {
  std::vector<RestRotation> turned;
  const glm::vec3 down(0.0f, -1.0f, 0.0f);
  for (const int arm : arms) {
    if (arm < 0) continue;
    const glm::vec3 shoulder(global[size_t(arm)][3]);
    // Which way the arm points: to its elbow (the child named a forearm, else the farthest child).
    int elbow = -1;
    float farthest = 0.0f;
    bool named = false;
    for (size_t n = 0; n < parent.size(); ++n) {
      if (parent[n] != arm) continue;
      const float length = glm::length(glm::vec3(global[n][3]) - shoulder);
      const bool forearm =
          keys[n].find("forearm") != std::string::npos || keys[n].find("lowerarm") != std::string::npos;
      if (length <= 1e-6f || (named && !forearm)) continue;
      if ((forearm && !named) || length > farthest) {
        elbow = int(n);
        farthest = length;
        named = named || forearm;
      }
    }
    if (elbow < 0) continue;
    const glm::vec3 along = glm::normalize(glm::vec3(global[size_t(elbow)][3]) - shoulder);
    const float from_vertical = glm::degrees(std::acos(std::clamp(glm::dot(along, down), -1.0f, 1.0f)));
    if (from_vertical < kRaisedArmDegrees) continue;
    glm::vec3 axis = glm::cross(along, down);
    if (glm::length(axis) < 1e-4f) continue;  // straight up: no side to lower it by
    axis = glm::normalize(axis);
    const float degrees = from_vertical - kRelaxedArmDegrees;
    const glm::mat4 turn = glm::translate(glm::mat4(1.0f), shoulder) *
                           glm::rotate(glm::mat4(1.0f), glm::radians(degrees), axis) *
                           glm::translate(glm::mat4(1.0f), -shoulder);
    for (size_t n = 0; n < parent.size(); ++n)
      if (is_below(int(n), arm, parent)) global[n] = turn * global[n];
    turned.push_back({names[size_t(arm)], axis, degrees, from_vertical, kRelaxedArmDegrees});
  }
  return turned;
}

}  // namespace mien::io

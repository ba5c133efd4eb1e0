// hardware_interface.cpp - how a ros2_control-style hardware interface and controller call
// the schoenflies C API (read / update / write), in plain C++17 without ROS so that it builds
// anywhere; docs/realtime.md shows the mapping onto ros2_control's classes.
//
//  - SchoenfliesSystem plays hardware_interface::SystemInterface: on_init() loads the robot,
//    read() fills the joint state interfaces (position, velocity), write() sends the effort
//    commands. Here the "drives" are the core's simulated plant (sf_plant_*); on a machine,
//    read() and write() talk to EtherCAT/CAN instead and nothing else changes.
//  - ComputedTorqueController plays controller_interface::ControllerInterface:
//    on_configure() builds the controller from a spec (allocates, may throw), update() runs
//    one sf_controller_step (real-time: no allocation, no exception, no I/O).
//
// Usage: hardware_interface ROBOT.toml SPEC REFERENCE.txt OUT.txt (formats as closed_loop.c).
// Build (shared library, pkg-config; see docs/realtime.md):
//   c++ -std=c++17 -O2 examples/cpp/hardware_interface.cpp $(pkg-config --cflags --libs schoenflies)
//       -Wl,-rpath,"$(pkg-config --variable=libdir schoenflies)"    (one command line; the rpath
//       lets the binary find libschoenflies_c.so)
// REFERENCE.txt: CartesianTrajectory.to_control_table (docs/realtime.md, "Running the examples").

#include <array>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "schoenflies.h"

namespace sf {

// Configuration-time errors become exceptions; the real-time path never throws.
class Error : public std::runtime_error {
  public:
    Error(const char *call, SfStatus status)
        : std::runtime_error(std::string(call) + ": " + sf_status_str(status) + ": " +
                             sf_last_error()),
          status(status) {}
    SfStatus status;
};

inline void check(SfStatus s, const char *call) {
    if (s != SF_OK) throw Error(call, s);
}

struct RobotFree {
    void operator()(SfRobot *p) const { sf_robot_free(p); }
};
struct ControllerFree {
    void operator()(SfController *p) const { sf_controller_free(p); }
};
struct PlantFree {
    void operator()(SfPlant *p) const { sf_plant_free(p); }
};
using Robot = std::unique_ptr<SfRobot, RobotFree>;
using Controller = std::unique_ptr<SfController, ControllerFree>;
using Plant = std::unique_ptr<SfPlant, PlantFree>;

inline Robot robot_from_toml(const std::string &text) {
    SfRobot *r = nullptr;
    check(sf_robot_from_toml(text.c_str(), &r), "sf_robot_from_toml");
    return Robot(r);
}

}  // namespace sf

// As hardware_interface::return_type and controller_interface::return_type.
enum class return_type { OK, ERROR };

using Vec4 = std::array<double, 4>;

// One Cartesian reference sample (pose [m, rad], its first and second time derivatives).
struct ReferenceSample {
    Vec4 pose, pose_dot, pose_ddot;
};

// The interfaces shared by hardware and controller (ros2_control: state and command
// interfaces "joint_i/position", "joint_i/velocity", "joint_i/effort").
struct JointInterfaces {
    Vec4 position{}, velocity{}, effort_command{};
};

class SchoenfliesSystem {
  public:
    // on_init: the robot description and the initial state of the (simulated) machine.
    void on_init(const SfRobot *robot, const ReferenceSample &start) {
        SfPlant *p = nullptr;
        sf::check(sf_plant_new(robot, "model = \"rigid\"\nfriction = \"params\"",
                               start.pose.data(), start.pose_dot.data(), &p),
                  "sf_plant_new");
        plant_.reset(p);
    }

    return_type read(JointInterfaces &joints) {
        Vec4 pose, pose_dot;
        return sf_plant_state(plant_.get(), pose.data(), pose_dot.data(), joints.position.data(),
                              joints.velocity.data()) == SF_OK
                   ? return_type::OK
                   : return_type::ERROR;
    }

    return_type write(const JointInterfaces &joints, double period) {
        return sf_plant_step(plant_.get(), joints.effort_command.data(), period) == SF_OK
                   ? return_type::OK
                   : return_type::ERROR;
    }

  private:
    sf::Plant plant_;
};

class ComputedTorqueController {
  public:
    // on_configure: allocates and parses; throws sf::Error with the library's message.
    void on_configure(const SfRobot *robot, const std::string &spec) {
        SfController *c = nullptr;
        sf::check(sf_controller_new(robot, spec.c_str(), &c), "sf_controller_new");
        controller_.reset(c);
        // The controller must belong to the machine the hardware interface drives.
        sf::check(sf_controller_check_robot(controller_.get(), robot), "sf_controller_check_robot");
    }

    // on_activate: a fresh start (warm starts, clock, saturation counters).
    void on_activate() { sf::check(sf_controller_reset(controller_.get()), "sf_controller_reset"); }

    // update: real-time. On error the effort command is left as it was and the message is
    // copied into a preallocated buffer for the non-real-time side to log.
    return_type update(double t, const ReferenceSample &ref, JointInterfaces &joints) {
        SfStatus s = sf_controller_step(controller_.get(), t, joints.position.data(),
                                        joints.velocity.data(), ref.pose.data(),
                                        ref.pose_dot.data(), ref.pose_ddot.data(),
                                        joints.effort_command.data());
        if (s != SF_OK) {
            std::snprintf(error_.data(), error_.size(), "%s: %s", sf_status_str(s), sf_last_error());
            return return_type::ERROR;
        }
        return return_type::OK;
    }

    const char *last_error() const { return error_.data(); }

  private:
    sf::Controller controller_;
    std::array<char, 1024> error_{};
};

static std::string read_text(const char *path) {
    std::ifstream f(path, std::ios::binary);
    if (!f) throw std::runtime_error(std::string("cannot open ") + path);
    return std::string(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

int main(int argc, char **argv) {
    if (argc != 5) {
        std::fprintf(stderr, "usage: %s ROBOT.toml SPEC REFERENCE.txt OUT.txt\n", argv[0]);
        return 2;
    }
    try {
        // ---- configuration ----
        sf::Robot robot = sf::robot_from_toml(read_text(argv[1]));
        std::istringstream ref_text(read_text(argv[3]));
        double t0 = 0.0, period = 0.0;
        long n = 0;
        if (!(ref_text >> t0 >> period >> n) || n < 2)
            throw std::runtime_error("reference: first line must be \"t0 period n\"");
        std::vector<ReferenceSample> reference(static_cast<size_t>(n));
        for (auto &r : reference)
            for (Vec4 *v : {&r.pose, &r.pose_dot, &r.pose_ddot})
                for (double &x : *v)
                    if (!(ref_text >> x)) throw std::runtime_error("reference: short file");
        std::vector<Vec4> effort_log(static_cast<size_t>(n));

        SchoenfliesSystem system;
        system.on_init(robot.get(), reference[0]);
        ComputedTorqueController controller;
        controller.on_configure(robot.get(), read_text(argv[2]));
        controller.on_activate();

        // ---- the control loop (ros2_control's controller manager: read, update, write) ----
        JointInterfaces joints;
        for (long k = 0; k < n; k++) {
            double t = t0 + static_cast<double>(k) * period;
            if (system.read(joints) != return_type::OK) {
                std::fprintf(stderr, "read failed at t = %.6f s: %s\n", t, sf_last_error());
                return 1;
            }
            if (controller.update(t, reference[static_cast<size_t>(k)], joints) != return_type::OK) {
                std::fprintf(stderr, "update failed at t = %.6f s: %s\n", t, controller.last_error());
                return 1;
            }
            effort_log[static_cast<size_t>(k)] = joints.effort_command;
            if (k + 1 < n && system.write(joints, period) != return_type::OK) {
                std::fprintf(stderr, "write failed at t = %.6f s: %s\n", t, sf_last_error());
                return 1;
            }
        }

        FILE *out = std::fopen(argv[4], "w");
        if (!out) throw std::runtime_error(std::string("cannot write ") + argv[4]);
        for (long k = 0; k < n; k++) {
            const Vec4 &e = effort_log[static_cast<size_t>(k)];
            std::fprintf(out, "%.17g %.17g %.17g %.17g %.17g\n", t0 + static_cast<double>(k) * period,
                         e[0], e[1], e[2], e[3]);
        }
        std::fclose(out);
        std::printf("hardware_interface: %ld cycles of read/update/write at %.0f Hz\n", n,
                    1.0 / period);
    } catch (const std::exception &e) {
        std::fprintf(stderr, "hardware_interface: %s\n", e.what());
        return 1;
    }
    return 0;
}

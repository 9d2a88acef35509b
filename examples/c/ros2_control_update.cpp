// nmp-ilc inside a ros2_control-style controller: the controller is built in `on_configure` (where
// ros2_control allows allocation), and `update()`, called by the controller manager once per control period
// in its real-time thread, reads the state interfaces, steps the learning controller (no allocation, no lock,
// no wait: real-time mode, the inversion and the law on nmp-ilc's worker thread) and writes the command
// interface. The hardware interface classes are a tiny mock of ros2_control's (no ROS needed), and `main`
// plays the controller manager with the paper's cart-pole as the hardware.
//
//   c++ -std=c++17 -O2 -ffp-contract=off -I crates/nmp-ilc-c/include examples/c/ros2_control_update.cpp
//       -L target/release -lnmp_ilc_c -Wl,-rpath,target/release -o ros2_control_update   (one line)
//
// tests/c_examples.rs (crates/nmp-ilc-c) builds and runs it.
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "nmp_ilc.h"

// --- A mock of the ros2_control types update() sees (hardware_interface, controller_interface). ---------
namespace hardware_interface {
enum class return_type { OK, ERROR };

// A state interface: a named, read-only view of a value the hardware owns.
class LoanedStateInterface {
public:
    LoanedStateInterface(std::string name, const double *value) : name_(std::move(name)), value_(value) {}
    const std::string &get_name() const { return name_; }
    double get_value() const { return *value_; }

private:
    std::string name_;
    const double *value_;
};

// A command interface: a named value the controller writes and the hardware reads.
class LoanedCommandInterface {
public:
    LoanedCommandInterface(std::string name, double *value) : name_(std::move(name)), value_(value) {}
    const std::string &get_name() const { return name_; }
    bool set_value(double v) {
        *value_ = v;
        return true;
    }

private:
    std::string name_;
    double *value_;
};
}  // namespace hardware_interface

namespace controller_interface {
using hardware_interface::return_type;

class ControllerInterface {
public:
    virtual ~ControllerInterface() = default;
    virtual return_type on_configure() = 0;
    virtual return_type update(double time_s, double period_s) = 0;
    std::vector<hardware_interface::LoanedStateInterface> state_interfaces_;
    std::vector<hardware_interface::LoanedCommandInterface> command_interfaces_;
};
}  // namespace controller_interface

// --- The controller. ---------------------------------------------------------------------------------------
class IlcController : public controller_interface::ControllerInterface {
public:
    explicit IlcController(std::string toml) : toml_(std::move(toml)) {}
    ~IlcController() override { nmp_ilc_free(ilc_); }

    // Non-real-time: build the controller, check the interfaces against its state and input names, and size
    // the buffers update() uses.
    controller_interface::return_type on_configure() override {
        if (nmp_ilc_abi_version() != NMP_ILC_ABI_VERSION) return report("the library's ABI version differs");
        NmpIlcOptions options = nmp_ilc_default_options();
        options.real_time = 1;
        if (nmp_ilc_from_toml(toml_.c_str(), "paper", &options, &ilc_) != NMP_ILC_STATUS_OK)
            return report("nmp_ilc_from_toml");
        size_t n = 0, m = 0;
        nmp_ilc_state_dim(ilc_, &n);
        nmp_ilc_input_dim(ilc_, &m);
        if (n != state_interfaces_.size() || m != command_interfaces_.size()) return report("interface count");
        for (size_t i = 0; i < n; i++) {
            if (name(nmp_ilc_state_name, i) != state_interfaces_[i].get_name()) return report("state name");
        }
        for (size_t j = 0; j < m; j++) {
            if (name(nmp_ilc_input_name, j) != command_interfaces_[j].get_name()) return report("input name");
        }
        z_.assign(n, 0.0);
        u_.assign(m, 0.0);
        return controller_interface::return_type::OK;
    }

    // Real-time: no allocation, no lock, bounded.
    controller_interface::return_type update(double /*time_s*/, double /*period_s*/) override {
        for (size_t i = 0; i < z_.size(); i++) z_[i] = state_interfaces_[i].get_value();
        NmpIlcStatus status = nmp_ilc_step(ilc_, z_.data(), z_.size(), u_.data(), u_.size());
        // On a failure u_ holds the last finite input: hold it, and let a non-real-time thread read the
        // message (nmp_ilc_last_error) and decide.
        for (size_t j = 0; j < u_.size(); j++) command_interfaces_[j].set_value(u_[j]);
        last_status_ = status;
        return status == NMP_ILC_STATUS_OK ? controller_interface::return_type::OK
                                           : controller_interface::return_type::ERROR;
    }

    NmpIlcController *ilc() const { return ilc_; }
    NmpIlcStatus last_status() const { return last_status_; }

private:
    using NameFn = NmpIlcStatus (*)(const NmpIlcController *, size_t, char *, size_t, size_t *);

    std::string name(NameFn fn, size_t index) const {
        size_t needed = 0;
        fn(ilc_, index, nullptr, 0, &needed);
        std::string s(needed, '\0');
        fn(ilc_, index, &s[0], s.size(), nullptr);
        s.resize(needed - 1);
        return s;
    }

    controller_interface::return_type report(const char *what) const {
        char message[512];
        nmp_ilc_last_error(ilc_, message, sizeof message);
        std::fprintf(stderr, "on_configure: %s: %s\n", what, message);
        return controller_interface::return_type::ERROR;
    }

    std::string toml_;
    NmpIlcController *ilc_ = nullptr;
    std::vector<double> z_, u_;
    NmpIlcStatus last_status_ = NMP_ILC_STATUS_OK;
};

// --- The hardware: the paper's cart-pole (eq. (2)), RK4 with the command held for one period. -----------
struct CartPole {
    double z[4] = {0.13, -0.13, -0.1, 0.2};
    double force = 0.0;

    void field(const double *y, double *out) const {
        const double m_c = 1.378, m_p = 0.051, g = 9.81, l = 0.352;
        double s = std::sin(y[2]), c = std::cos(y[2]), w2 = y[3] * y[3];
        double inv_m = 1.0 / (m_c + m_p * s * s);
        out[0] = y[1];
        out[1] = (-m_p * g * s * c + m_p * l * w2 * s + force) * inv_m;
        out[2] = y[3];
        out[3] = ((m_c + m_p) * g / l * s - m_p * w2 * s * c - force * c / l) * inv_m;
    }

    void advance(double h) {
        double k1[4], k2[4], k3[4], k4[4], y[4];
        field(z, k1);
        for (int i = 0; i < 4; i++) y[i] = z[i] + k1[i] * (0.5 * h);
        field(y, k2);
        for (int i = 0; i < 4; i++) y[i] = z[i] + k2[i] * (0.5 * h);
        field(y, k3);
        for (int i = 0; i < 4; i++) y[i] = z[i] + k3[i] * h;
        field(y, k4);
        for (int i = 0; i < 4; i++) z[i] = z[i] + (k1[i] + (k2[i] + k3[i]) * 2.0 + k4[i]) * (h / 6.0);
    }
};

// The controller manager: configure, then update() once per period until learning ends.
int main() {
    CartPole hardware;
    IlcController controller("[simulation]\niterations = 3\n");
    const char *states[] = {"x_c", "x_c_dot", "theta", "theta_dot"};
    for (int i = 0; i < 4; i++) controller.state_interfaces_.emplace_back(states[i], &hardware.z[i]);
    controller.command_interfaces_.emplace_back("u", &hardware.force);
    if (controller.on_configure() != controller_interface::return_type::OK) return 1;

    double h = 0.0;
    nmp_ilc_control_period(controller.ilc(), &h);
    bool learning = true;
    unsigned long long updates = 0;
    while (learning) {
        if (controller.update(updates * h, h) != controller_interface::return_type::OK) {
            char message[512];
            nmp_ilc_last_error(controller.ilc(), message, sizeof message);
            std::fprintf(stderr, "update: %s: %s\n", nmp_ilc_status_name(controller.last_status()), message);
            return 3;
        }
        hardware.advance(h);
        updates++;
        nmp_ilc_is_learning(controller.ilc(), &learning);
    }
    size_t iterations = 0;
    NmpIlcStopReason reason;
    NmpIlcMetrics last;
    last.size = sizeof last;
    nmp_ilc_iteration(controller.ilc(), &iterations);
    nmp_ilc_stop_reason(controller.ilc(), &reason, nullptr);
    if (nmp_ilc_last_metrics(controller.ilc(), &last) != NMP_ILC_STATUS_OK) return 4;
    std::printf("iterations %zu stop %s error_rms %.17g\n", iterations,
                nmp_ilc_stop_reason_name(static_cast<uint32_t>(reason)), last.error_rms);
    return reason == NMP_ILC_STOP_REASON_BUDGET ? 0 : 5;
}

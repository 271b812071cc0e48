// The client's two threads: the worker (the only caller of libypspur) and the watchdog.
#include "client_shared.hpp"

namespace dichflow::tfrog {


void worker_main(std::shared_ptr<Client::Shared> s) {
  const auto hb_period = s->opts.heartbeat_period;
  auto next_heartbeat = clock::now() + hb_period;
  std::unique_lock lk(s->m);
  for (;;) {
    auto ready = [&] { return s->quit || s->abandoned || !s->tasks.empty() || s->pending_vel; };
    if (hb_period.count() > 0)
      s->cv_work.wait_until(lk, next_heartbeat, ready);
    else
      s->cv_work.wait(lk, ready);
    if (s->abandoned) break;  // the client is gone; never call into libypspur again
    // The heartbeat is due whatever else is queued: a steady stream of commands must not hide a dead coordinator.
    if (hb_period.count() > 0 && clock::now() >= next_heartbeat) {
      next_heartbeat = clock::now() + hb_period;
      if (s->state == State::Connected && !s->quit) {
        lk.unlock();
        try {
          s->heartbeat();
        } catch (const Client::Shared::Abandoned&) {
        }
        lk.lock();
        continue;
      }
    }
    if (!s->tasks.empty()) {
      auto task = std::move(s->tasks.front());
      s->tasks.pop_front();
      lk.unlock();
      try {
        task();
      } catch (const Client::Shared::Abandoned&) {
      }
      lk.lock();
      continue;
    }
    if (s->pending_vel) {
      const auto [v, w] = *s->pending_vel;
      s->pending_vel.reset();
      lk.unlock();
      try {
        s->run_velocity(v, w);
      } catch (const Client::Shared::Abandoned&) {
      }
      lk.lock();
      continue;
    }
    if (s->quit) break;
  }
  s->worker_exited = true;
  if (s->abandoned) g_stuck_workers.fetch_sub(1);
  s->cv_exit.notify_all();
}

void watchdog_main(std::shared_ptr<Client::Shared> s) {
  using std::chrono::milliseconds;
  const auto period = std::clamp(std::min(s->opts.command_timeout, s->opts.call_timeout) / 10,
                                 milliseconds(1), milliseconds(10));
  std::unique_lock lk(s->m);
  while (!s->quit) {
    s->cv_watchdog.wait_for(lk, period);
    if (s->quit) break;
    std::vector<Event> events;

    const std::int64_t started = s->call_start_ns.load();
    if (started != 0 && s->state != State::Lost &&
        now_ns() - started > std::chrono::nanoseconds(s->opts.call_timeout).count()) {
      const char* name = s->call_name.load();
      const std::string why = stopped_answering(
          s->msq_key, std::string(name ? name : "a libypspur call") + " did not return within " + ms(s->opts.call_timeout));
      if (s->mark_lost_locked(why)) events.push_back(Event{EventKind::ConnectionLost, why});
    }

    // The dead-man supervisor must not vanish unnoticed (killed, crashed): without it a later death of this
    // process would leave the robot driving. Stop the robot and fail the client, so that the run ends.
    std::optional<std::string> supervisor_gone;
    if (s->state == State::Connected && s->supervisor.running() && s->supervisor.gone()) {
      s->pending_vel.reset();
      s->watchdog_armed = false;
      Client::Shared* raw = s.get();
      s->tasks.emplace_front([raw] { raw->stop_now(); });
      s->cv_work.notify_one();
      supervisor_gone = "the dead-man supervisor dichflow-tfrog-supervisor (pid " + std::to_string(s->supervisor.pid()) +
                        ") exited, so nothing would stop the robot if this process died: robot stopped; "
                        "start the run again";
    }

    if (s->state == State::Connected && s->watchdog_armed &&
        clock::now() - s->last_command > s->opts.command_timeout) {
      // The coordinator keeps executing the last YPSpur_vel for ever, so we must stop it ourselves.
      s->watchdog_armed = false;
      s->pending_vel.reset();
      ++s->st.watchdog_stops;
      Client::Shared* raw = s.get();  // tasks run on the worker, which owns a reference
      s->tasks.emplace_front([raw] { raw->stop_now(); });
      s->cv_work.notify_one();
      events.push_back(Event{EventKind::WatchdogStop,
                             "no command for " + ms(s->opts.command_timeout) + ": robot stopped"});
    }

    if (!events.empty() || supervisor_gone) {
      lk.unlock();
      for (auto& e : events) s->emit(e.kind, std::move(e.message));
      if (supervisor_gone) s->fail(*supervisor_gone);  // the stop task above still runs on the worker
      lk.lock();
    }
  }
}

}  // namespace dichflow::tfrog

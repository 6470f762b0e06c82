"""The Run tab in a real browser: the launcher's form is the server's configuration schema,
LAZY with the default configuration is followed live to ``solved`` with its plan, and a bad
configuration field gets the server's message next to it."""

from __future__ import annotations

from playwright.sync_api import Request

from tests.server.conftest import wait_runs
from tests.web.workbench_page import open_page, random_problem, small_problems, workbench_server

# records each text the expansions counter shows, with the run's status at that moment
WATCH_COUNTER = """() => {
  window.__seen = [];
  const counter = document.querySelector('[data-testid=counter-expansions]');
  const status = document.querySelector('[data-testid=run-status]');
  new MutationObserver(() => window.__seen.push([counter.textContent, status.textContent]))
    .observe(counter, {childList: true, characterData: true, subtree: true});
}"""


def test_the_form_has_an_input_per_config_field(browser, tmp_path):
    with (
        workbench_server(tmp_path) as (url, client),
        open_page(browser, url, tmp_path / "screens") as p,
    ):
        p.tab("run")
        form = p.page.locator("form[data-testid=launch-form]")
        form.locator("fieldset[data-config='0']").wait_for()
        config = client.get("/solver-config").json()
        for name, prop in config["schema"]["properties"].items():
            field = form.locator(f"fieldset[data-config='0'] [name={name}]")
            assert field.count() == 1, name
            tag = field.evaluate("e => e.tagName + ':' + (e.type || '')")
            default = config["defaults"][name]
            if "enum" in prop:
                assert tag == "SELECT:select-one" and field.input_value() == default, name
            elif prop.get("type") == "boolean":
                assert tag == "INPUT:checkbox" and field.is_checked() == default, name
            elif prop.get("type") == "integer":
                assert tag == "INPUT:number" and field.input_value() == str(default), name
            elif default is None:  # optional: empty stands for none
                assert field.input_value() == "", name
        assert form.locator("[name=seeds]").input_value() == "0"
        assert form.locator("[name=time_limit]").input_value() == "60"
        p.page.click("[data-testid=add-config]")
        assert form.locator("fieldset[data-config='1'] [name=search]").count() == 1
        field = form.locator("fieldset[data-config='1'] [name=n_max]")
        assert field.get_attribute("data-field") == "configs[1].n_max"
        p.shot("form")


def test_a_named_configuration_fills_the_form_and_is_sent_by_name(browser, tmp_path):
    with (
        workbench_server(tmp_path) as (url, client),
        open_page(browser, url, tmp_path / "screens") as p,
    ):
        (problem,) = small_problems(client, 1)
        named = client.get("/solver-config").json()["named"]
        p.tab("run")
        fieldset = p.page.locator("fieldset[data-config='0']")
        chooser = fieldset.locator("[data-testid=named-config]")
        chooser.wait_for()
        options = chooser.locator("option").evaluate_all("os => os.map(o => o.value)")
        assert options == ["", *named]
        # choosing a name fills the fields it sets; (none) puts the defaults back
        chooser.select_option("beam10")
        assert fieldset.locator("[name=search]").input_value() == "beam"
        assert fieldset.locator("[name=beam_width]").input_value() == "10"
        assert fieldset.locator("[name=policy]").input_value() == "gat"
        assert fieldset.locator("[name=model]").input_value() == "default"
        assert chooser.get_attribute("title") == named["beam10"]["description"]
        chooser.select_option("")
        assert fieldset.locator("[name=priority]").input_value() == "astar"
        assert fieldset.locator("[name=beam_width]").input_value() == "1"
        chooser.select_option("search-only")
        fieldset.locator("[name=n_max]").fill("4")  # a field changed after the name
        p.emit("problem", problem)
        p.page.click("[data-testid=launch-run]")
        p.page.locator("[data-testid=launch-message]").filter(has_text="queued").wait_for()
        (listed,) = client.get("/runs").json()["runs"]
        config = client.get(f"/runs/{listed['id']}").json()["config"]
        assert config["name"] == "search-only" and config["n_max"] == 4
        assert (config["priority"], config["policy"]) == ("levints", "uniform")
        # the run view sums the configuration up relative to its name
        p.page.locator("p.run-info").filter(has_text="· search-only, n_max=4").wait_for()
        p.shot("named-config")


def test_launch_lazy_follow_it_live_and_see_the_plan(browser, tmp_path):
    with (
        workbench_server(tmp_path) as (url, client),
        open_page(browser, url, tmp_path / "screens") as p,
    ):
        problem = random_problem(client)
        p.tab("run")
        p.page.locator("fieldset[data-config='0']").wait_for()
        p.emit("problem", problem)
        p.page.evaluate(WATCH_COUNTER)
        p.page.click("[data-testid=launch-run]")
        status = p.page.locator("[data-testid=run-status]")
        status.filter(has_text="solved").wait_for(timeout=60000)
        p.shot("solved")
        (listed,) = client.get("/runs").json()["runs"]
        run = client.get(f"/runs/{listed['id']}").json()
        assert run["status"] == "solved" and run["problem_id"] == problem
        # the counter moved while the run was running: a positive count before `solved`
        seen = p.page.evaluate("window.__seen")
        live = [int(text) for text, s in seen if s in ("queued", "running") and text.isdigit()]
        assert live and max(live) > 0, seen
        counters = {
            "expansions": run["stats"]["expansions"],
            "skeletons": run["stats"]["skeletons"],
            "stream-evaluations": run["stats"]["stream_evaluations"],
        }
        for name, value in counters.items():
            assert p.page.inner_text(f"[data-testid=counter-{name}]") == str(value), name
        assert float(p.page.inner_text("[data-testid=counter-planner-time]")) >= 0
        assert p.page.inner_text("[data-testid=run-message]") == run["message"]
        # the plan: one item per action, with its bound values
        plan = p.page.locator("[data-testid=plan] > li")
        actions = run["plan"]["actions"]
        assert plan.count() == len(actions) > 0
        for i, action in enumerate(actions):
            text = plan.nth(i).inner_text()
            assert action["name"] in text and all(f"{k} =" in text for k in action["bindings"])
        # each skeleton found is listed with its actions; the solving one is marked
        skeletons = p.page.locator("[data-testid=skeleton-list] > li")
        assert skeletons.count() == run["stats"]["skeletons"]
        assert "solved" in skeletons.last.inner_text()
        latencies = p.page.evaluate("window.lazytampMetrics.eventLatencies")
        assert latencies and all(0 <= x < 60 for x in latencies)


def test_a_bad_config_field_shows_the_message_next_to_it(browser, tmp_path):
    with (
        workbench_server(tmp_path) as (url, client),
        open_page(browser, url, tmp_path / "screens") as p,
    ):
        (problem,) = small_problems(client, 1)
        p.tab("run")
        field = p.page.locator("fieldset[data-config='0'] [name=beam_width]")
        field.wait_for()
        p.emit("problem", problem)
        p.expect_refusal(422)
        field.fill("0")
        p.page.click("[data-testid=launch-run]")
        error = p.page.locator('.field-error[data-error-for="configs[0].beam_width"]')
        error.wait_for()
        assert "greater than or equal to 1" in error.inner_text()
        # next to the field: its next sibling, and the field is marked
        assert field.evaluate("e => e.nextElementSibling.dataset.errorFor") == (
            "configs[0].beam_width"
        )
        assert "invalid" in (field.get_attribute("class") or "")
        p.shot("bad-field")
        assert client.get("/runs").json()["total"] == 0
        # seeds are checked on the page; a fixed field clears the message
        field.fill("2")
        p.page.fill("[name=seeds]", "1, x")
        p.page.click("[data-testid=launch-run]")
        p.page.locator('.field-error[data-error-for="seeds"]').wait_for()
        assert p.page.locator('.field-error[data-error-for="configs[0].beam_width"]').count() == 0
        assert client.get("/runs").json()["total"] == 0


def test_refinement_failures_are_listed_and_select_their_cg_keys(browser, tmp_path):
    with (
        workbench_server(tmp_path) as (url, client),
        open_page(browser, url, tmp_path / "screens") as p,
    ):
        # the 5th small problem has an obstructed goal block: skeletons fail before one solves
        problem = small_problems(client, 5)[4]
        (run_id,) = client.post("/runs", json={"problem": problem}).json()["runs"]
        (run,) = wait_runs(client, [run_id])
        assert run["status"] == "solved" and run["stats"]["skeletons"] > 1, run
        p.listen("failure")
        p.tab("run")
        p.emit("run", run_id)
        status = p.page.locator("[data-testid=run-status]").filter(has_text="solved")
        status.wait_for()
        skeletons = p.page.locator("[data-testid=skeleton-list] > li")
        failures = p.page.locator("[data-testid=failure-list] > li")
        # a finished run's stored events are replayed: every skeleton but the last one failed
        skeletons.nth(run["stats"]["skeletons"] - 1).wait_for()
        assert skeletons.count() == run["stats"]["skeletons"]
        assert failures.count() == run["stats"]["skeletons"] - 1
        assert "refinement failed" in skeletons.first.inner_text()
        first = failures.first
        assert first.get_attribute("data-skeleton-id") == "0"
        assert "skeleton #1 · action" in first.inner_text()
        assert "failing stream" in first.inner_text()
        first.click()
        chosen = p.heard("failure")
        assert chosen["run"] == run_id and chosen["cg_keys"]
        assert f"action {chosen['action_index']}" in first.inner_text()
        # the keys are those of stream instances that failed in this run (Φ: attempts > successes)
        phi = {r["key"]: r for r in client.get(f"/runs/{run_id}/feasibility").json()["rows"]}
        assert all(phi[k]["attempts"] > phi[k]["successes"] for k in chosen["cg_keys"])
        assert chosen["cg_keys"][-1] in first.inner_text()  # the last failing key is shown
        p.shot("failures")


def test_a_dropped_event_stream_resumes_after_the_last_event_id(browser, tmp_path):
    with (
        workbench_server(tmp_path) as (url, client),
        open_page(browser, url, tmp_path / "screens") as p,
    ):
        problem = small_problems(client, 5)[4]
        (run_id,) = client.post("/runs", json={"problem": problem}).json()["runs"]
        (run,) = wait_runs(client, [run_id])
        frames = client.get(f"/runs/{run_id}/events").text.split("\n\n")
        # the first connection carries the events up to the first skeleton, then drops
        cut = next(i for i, f in enumerate(frames) if "event: skeleton_found" in f)
        last_id = int(frames[cut].split("\n")[0].removeprefix("id: "))
        first_part = "retry: 100\n\n" + "\n\n".join(frames[: cut + 1]) + "\n\n"
        calls: list[str] = []

        def events(route):
            calls.append(route.request.url)
            if len(calls) == 1:
                route.fulfill(status=200, content_type="text/event-stream", body=first_part)
            else:
                route.continue_()

        p.page.route(f"**/runs/{run_id}/events", events)
        # (the Last-Event-ID header is added below what playwright shows of a request; what
        # the server answered shows it: the resumed stream starts after the last id)
        # (the handler only keeps the request: a body read inside it is a nested call, and the
        # test could go on before that read had returned, then wait for an event already seen)
        finished: list[Request] = []
        p.page.on("requestfinished", lambda r: r.url.endswith("/events") and finished.append(r))
        p.tab("run")
        p.emit("run", run_id)
        skeletons = p.page.locator("[data-testid=skeleton-list] > li")
        skeletons.nth(run["stats"]["skeletons"] - 1).wait_for()
        p.page.locator("[data-testid=failure-list] > li").first.wait_for()
        while len(finished) < 2:
            p.page.wait_for_event("requestfinished", timeout=10000)
        bodies = [r.response().text() for r in finished]
        assert len(calls) == 2
        assert bodies[1].startswith(f"id: {last_id + 1}\n"), bodies[1][:200]
        # each event shown once: no skeleton twice
        assert skeletons.count() == run["stats"]["skeletons"]
        ids = [skeletons.nth(i).get_attribute("data-skeleton-id") for i in range(skeletons.count())]
        assert ids == [str(i) for i in range(len(ids))]

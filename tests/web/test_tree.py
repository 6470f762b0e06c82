"""The search-tree panel in a real browser: a solved run's tree shows its skeletons and a
skeleton's computation graph; opening a node loads its children; a stored 20,000-node tree
shows its first level quickly, a page of a wide level at a time, never the whole tree."""

from __future__ import annotations

from bench.workbench import store_synthetic_run, tree_first_render
from tests.web.workbench_page import open_page, server_config, solved_run, workbench_server

READY = '[data-testid=tree-ready][data-run="{}"]'


def show_tree(p, run: int) -> None:
    p.emit("tab", "tree")
    p.emit("run", run)
    p.page.wait_for_selector(READY.format(run), timeout=10000)


def test_a_solved_runs_skeleton_shows_its_cg(browser, tmp_path):
    with workbench_server(tmp_path) as (url, api):
        run = solved_run(api)
        skeletons = api.get(f"/runs/{run}/tree/skeletons").json()
        assert skeletons["total"] >= 1
        last = skeletons["nodes"][-1]
        detail = api.get(f"/runs/{run}/tree/nodes/{last['node_id']}").json()
        with open_page(browser, url, tmp_path / "screens") as p:
            show_tree(p, run)
            # the root is shown; the skeleton list opens the tree down to a skeleton's node
            assert p.page.locator("[data-testid=tree-root] > li[data-node-id]").count() >= 1
            p.page.click(f"[data-testid=tree-skeletons] [data-skeleton-id='{last['skeleton_id']}']")
            node = p.page.locator(f"li[data-node-id='{last['node_id']}']")
            node.wait_for(timeout=10000)
            assert node.get_attribute("data-status") == "refined", p.where()
            cg = p.page.locator("[data-testid=node-detail] [data-testid=node-cg] tbody tr")
            cg.first.wait_for(timeout=10000)
            assert cg.count() == len(detail["skeleton"]["cg"]) > 0, p.where()
            path = p.page.locator("[data-testid=node-path] li")
            assert path.all_inner_texts() == detail["actions"], p.where()
            outcome = p.page.locator("[data-testid=node-outcome]")
            assert outcome.get_attribute("data-outcome") == "refined"
            # clicking the node's row again shows the same CG
            p.page.click("[data-testid=node-detail] h3")  # somewhere harmless
            node.locator(":scope > .node-row").click()
            p.page.wait_for_selector("[data-testid=node-cg] tbody tr")
            p.shot("skeleton")
            # one node is the solution's
            assert p.page.locator("li[data-status=refined]").count() == 1


def test_opening_a_node_loads_its_children(browser, tmp_path):
    with workbench_server(tmp_path) as (url, api):
        run = solved_run(api)
        (root,) = api.get(f"/runs/{run}/tree/children").json()["nodes"]
        kids = api.get(f"/runs/{run}/tree/children", params={"parent": root["node_id"]})
        expected = [n["node_id"] for n in kids.json()["nodes"]]
        assert expected
        with open_page(browser, url, tmp_path / "screens") as p:
            show_tree(p, run)
            item = p.page.locator(f"li[data-node-id='{root['node_id']}']")
            assert item.locator(":scope > ul li[data-node-id]").count() == 0  # not loaded yet
            title = item.locator(":scope > .node-row").get_attribute("title")
            assert f"depth {root['depth']}" in title and "priority" in title
            item.locator(":scope > .node-row [data-testid=tree-toggle]").click()
            children = item.locator(":scope > ul > li[data-node-id]")
            children.first.wait_for(timeout=10000)
            shown = [int(x) for x in children.evaluate_all("els => els.map(e => e.dataset.nodeId)")]
            assert shown == expected, p.where()
            assert item.get_attribute("aria-expanded") == "true"
            item.locator(":scope > .node-row [data-testid=tree-toggle]").click()  # collapse
            assert item.get_attribute("aria-expanded") == "false"
            assert not item.locator(":scope > ul").is_visible()


def test_a_20000_node_tree_renders_its_first_level_within_2_s(browser, tmp_path):
    run = store_synthetic_run(server_config(tmp_path).db_path, 20000)
    with (
        workbench_server(tmp_path) as (url, api),
        open_page(browser, url, tmp_path / "screens") as p,
    ):
        seconds = tree_first_render(p.page, run)
        assert seconds < 2.0, f"first level in {seconds:.2f} s ({p.where()})"
        assert "20000 nodes" in p.page.inner_text(READY.format(run))
        root = p.page.locator("[data-testid=tree-root] > li[data-node-id='0']")
        root.locator(":scope > .node-row [data-testid=tree-toggle]").click()
        level = root.locator(":scope > ul > li[data-node-id]")
        level.first.wait_for(timeout=10000)
        assert level.count() == 100, p.where()  # one page of the root's 250 children
        more = root.locator(":scope > ul > li > [data-testid=tree-more]")
        assert "150 of 250" in more.inner_text()
        more.click()
        p.page.wait_for_function(
            "(sel) => document.querySelectorAll(sel).length === 200",
            arg="[data-testid=tree-root] > li > ul > li[data-node-id]",
        )
        p.shot("wide")
        # never the whole tree: pages of children only
        tree_reads = [u for u in p.requests if "/runs/" in u and "/tree" in u]
        assert all("/tree/" in u or "limit=1" in u for u in tree_reads), tree_reads
        assert p.page.locator("li[data-node-id]").count() == 201

        # a skeleton deep in the tree: the list opens the levels down to it, paging as needed
        first = api.get(f"/runs/{run}/tree/skeletons", params={"limit": 1}).json()
        (node,) = first["nodes"]
        p.page.click("[data-testid=tree-skeletons] [data-skeleton-id='0']")
        item = p.page.locator(f"li[data-node-id='{node['node_id']}'][data-status=failed]")
        item.wait_for(timeout=10000)
        outcome = p.page.locator("[data-testid=node-outcome][data-outcome=failed]")
        outcome.wait_for(timeout=10000)
        assert f"reach(n{node['node_id']})" in outcome.inner_text(), p.where()
        assert p.page.locator("[data-testid=node-path] li").count() == node["depth"]
        # its failing stream instance, shown in Φ
        p.page.click("[data-testid=show-in-phi]")
        p.page.wait_for_selector(
            f'[data-testid=phi-table] tr.highlight[data-key="reach(n{node["node_id"]})"]'
        )
        assert p.page.locator("[data-panel=phi]").is_visible()

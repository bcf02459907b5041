# docs/conf.py is Sphinx's configuration, not a module with tests; _build/ is the built site.
collect_ignore = ["conf.py"]
collect_ignore_glob = ["_build/*"]

"""Navigation through clutter: point mass, random circles, clicks as the human's input.

``NavigationPlanner(config).plan(scenario, condition)`` is the entry point;
``load_nav_scenario`` reads the scenario format of DESIGN.md section 4.
"""

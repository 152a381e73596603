"""The course: the lectures' site, exercises, the explorer, its dashboard and web app.

* :mod:`~agecharge_edu.course.site`: :func:`~agecharge_edu.course.site.build_course`,
  the lectures as an offline site (``lectures --html``);
* :mod:`~agecharge_edu.course.exercises`: ``check`` and ``solution``;
* :mod:`~agecharge_edu.course.explorer`: :class:`~agecharge_edu.course.explorer.Explorer`,
  lecture 07's engine;
* :mod:`~agecharge_edu.course.dashboard`: its ipywidgets dashboard;
* :mod:`~agecharge_edu.course.webapp`: ``explore``, the dashboard served by Voila.
"""

"""The course: the lectures' offline site (:mod:`~agecharge_edu.course.site`), the
exercises, lecture 08's explorer, its ipywidgets dashboard and its Voila web app."""

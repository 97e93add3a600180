"""The short scenario the campaign tests sweep: a 1.5 m hop in the window world, no landing."""

HOP = """
name = "hop"
[world]
builtin = "window"
[mission]
start = [1.5, 3.0, 1.0]
goal = [3.0, 3.0, 1.0]
land = false
[simulation]
settle_time = 0.5
"""

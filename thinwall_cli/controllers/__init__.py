"""Controller design and time responses: the lifted control model and PBH (ch. 3.2, 4.1), LQG
(ch. 4), mu-synthesis (ch. 5), the output-derivative tuning (ch. 6, 7) and its metrics."""

; Paper 003's running example (Figures 2-5): one rover B, a rock r, a lander L.
(define (domain tree_rover)
  (:requirements :strips :typing)
  (:types rover waypoint rock lander)
  (:predicates (at ?r - rover ?w - waypoint) (link ?a ?b - waypoint)
               (rock_at ?k - rock ?w - waypoint) (has ?r - rover ?k - rock)
               (lander_at ?l - lander ?w - waypoint) (visible ?a ?b - waypoint)
               (communicated ?k - rock))
  (:action navigate
    :parameters (?r - rover ?a ?b - waypoint)
    :precondition (and (at ?r ?a) (link ?a ?b))
    :effect (and (not (at ?r ?a)) (at ?r ?b)))
  (:action analyze
    :parameters (?k - rock ?r - rover ?w - waypoint)
    :precondition (and (at ?r ?w) (rock_at ?k ?w))
    :effect (and (has ?r ?k) (not (rock_at ?k ?w))))
  (:action communicate
    :parameters (?k - rock ?r - rover ?l - lander ?w ?x - waypoint)
    :precondition (and (at ?r ?w) (has ?r ?k) (lander_at ?l ?x) (visible ?w ?x))
    :effect (communicated ?k)))

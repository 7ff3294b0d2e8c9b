; Rovers, numeric (IPC 2002 numeric track), written out for paper 002's experiments: rovers
; drive between waypoints, sample soil and rock, calibrate cameras and take images, and send
; the data to the lander, all paid for with energy, which solar recharging restores at
; waypoints in the sun. (The IPC's communicate actions delete and re-add `available` and
; `channel_free` in one step, which changes nothing; they are left out here.)
(define (domain rover)
  (:requirements :typing :fluents)
  (:types rover waypoint store camera mode lander objective)
  (:predicates (at ?x - rover ?y - waypoint) (at_lander ?x - lander ?y - waypoint)
               (can_traverse ?r - rover ?x - waypoint ?y - waypoint)
               (equipped_for_soil_analysis ?r - rover) (equipped_for_rock_analysis ?r - rover)
               (equipped_for_imaging ?r - rover) (empty ?s - store) (full ?s - store)
               (have_rock_analysis ?r - rover ?w - waypoint)
               (have_soil_analysis ?r - rover ?w - waypoint)
               (calibrated ?c - camera ?r - rover) (supports ?c - camera ?m - mode)
               (visible ?w - waypoint ?p - waypoint)
               (have_image ?r - rover ?o - objective ?m - mode)
               (communicated_soil_data ?w - waypoint) (communicated_rock_data ?w - waypoint)
               (communicated_image_data ?o - objective ?m - mode)
               (at_soil_sample ?w - waypoint) (at_rock_sample ?w - waypoint)
               (visible_from ?o - objective ?w - waypoint) (store_of ?s - store ?r - rover)
               (calibration_target ?i - camera ?o - objective) (on_board ?i - camera ?r - rover)
               (in_sun ?w - waypoint))
  (:functions (energy ?r - rover) (recharges))
  (:action navigate
    :parameters (?x - rover ?y - waypoint ?z - waypoint)
    :precondition (and (can_traverse ?x ?y ?z) (at ?x ?y) (visible ?y ?z) (>= (energy ?x) 8))
    :effect (and (decrease (energy ?x) 8) (not (at ?x ?y)) (at ?x ?z)))
  (:action recharge
    :parameters (?x - rover ?w - waypoint)
    :precondition (and (at ?x ?w) (in_sun ?w) (<= (energy ?x) 80))
    :effect (and (increase (energy ?x) 20) (increase (recharges) 1)))
  (:action sample_soil
    :parameters (?x - rover ?s - store ?p - waypoint)
    :precondition (and (at ?x ?p) (>= (energy ?x) 3) (at_soil_sample ?p)
                       (equipped_for_soil_analysis ?x) (store_of ?s ?x) (empty ?s))
    :effect (and (not (empty ?s)) (full ?s) (decrease (energy ?x) 3)
                 (have_soil_analysis ?x ?p) (not (at_soil_sample ?p))))
  (:action sample_rock
    :parameters (?x - rover ?s - store ?p - waypoint)
    :precondition (and (at ?x ?p) (>= (energy ?x) 5) (at_rock_sample ?p)
                       (equipped_for_rock_analysis ?x) (store_of ?s ?x) (empty ?s))
    :effect (and (not (empty ?s)) (full ?s) (decrease (energy ?x) 5)
                 (have_rock_analysis ?x ?p) (not (at_rock_sample ?p))))
  (:action drop
    :parameters (?x - rover ?y - store)
    :precondition (and (store_of ?y ?x) (full ?y))
    :effect (and (not (full ?y)) (empty ?y)))
  (:action calibrate
    :parameters (?r - rover ?i - camera ?t - objective ?w - waypoint)
    :precondition (and (equipped_for_imaging ?r) (>= (energy ?r) 2) (calibration_target ?i ?t)
                       (at ?r ?w) (visible_from ?t ?w) (on_board ?i ?r))
    :effect (and (decrease (energy ?r) 2) (calibrated ?i ?r)))
  (:action take_image
    :parameters (?r - rover ?p - waypoint ?o - objective ?i - camera ?m - mode)
    :precondition (and (calibrated ?i ?r) (on_board ?i ?r) (equipped_for_imaging ?r)
                       (supports ?i ?m) (visible_from ?o ?p) (at ?r ?p) (>= (energy ?r) 1))
    :effect (and (have_image ?r ?o ?m) (not (calibrated ?i ?r)) (decrease (energy ?r) 1)))
  (:action communicate_soil_data
    :parameters (?r - rover ?l - lander ?p - waypoint ?x - waypoint ?y - waypoint)
    :precondition (and (at ?r ?x) (at_lander ?l ?y) (have_soil_analysis ?r ?p)
                       (visible ?x ?y) (>= (energy ?r) 4))
    :effect (and (communicated_soil_data ?p) (decrease (energy ?r) 4)))
  (:action communicate_rock_data
    :parameters (?r - rover ?l - lander ?p - waypoint ?x - waypoint ?y - waypoint)
    :precondition (and (at ?r ?x) (at_lander ?l ?y) (have_rock_analysis ?r ?p)
                       (visible ?x ?y) (>= (energy ?r) 4))
    :effect (and (communicated_rock_data ?p) (decrease (energy ?r) 4)))
  (:action communicate_image_data
    :parameters (?r - rover ?l - lander ?o - objective ?m - mode ?x - waypoint ?y - waypoint)
    :precondition (and (at ?r ?x) (at_lander ?l ?y) (have_image ?r ?o ?m) (visible ?x ?y)
                       (>= (energy ?r) 6))
    :effect (and (communicated_image_data ?o ?m) (decrease (energy ?r) 6))))
